"""The background task that compiles the toolkit's kernels when the plugin loads."""

from qgis.core import QgsApplication


def test_loading_the_plugin_starts_the_compile_task(plugin):
    from indoortopo import _compile
    from indoortopo_qgis.warmup import CompileTask

    from qgis.PyQt import sip

    task = plugin.compile_task
    assert isinstance(task, CompileTask)
    if not sip.isdeleted(task):  # the task manager deletes a finished task
        assert task.description() == CompileTask.DESCRIPTION
    # registered with QGIS's task manager (it may have finished, and then left it, already)
    running = [t for t in QgsApplication.taskManager().tasks() if t.description() == CompileTask.DESCRIPTION]
    assert running or task.done.is_set()
    assert task.done.wait(1800)
    assert task.error is None
    assert _compile.cold() == []  # the first algorithm run finds every kernel compiled
    assert set(task.compiled) <= set(_compile.kernel_names())
    assert all(isinstance(v, float) for v in task.compiled.values())


def test_the_compile_task_does_nothing_when_the_cache_is_warm(plugin):
    from indoortopo import _compile
    from indoortopo_qgis.warmup import CompileTask

    assert plugin.compile_task.done.wait(1800)
    assert _compile.cold() == []
    task = CompileTask()
    assert task.run() is True  # in this thread: nothing to compile
    assert task.compiled == {}
