"""Compiling the toolkit's kernels in the background when the plugin loads.

numba compiles the kernels the first time they run and caches them on disk;
without this task the first *Rooms and doors* run on a machine would wait
for that (a minute or more).  The task runs :func:`indoortopo._compile.compile_kernels`
in QGIS's task manager, in worker processes of QGIS's Python where it can
find one (in QGIS's own thread otherwise), and does nothing when every
kernel is cached already.  An algorithm started meanwhile waits for the
task instead of compiling a second time (see :func:`indoortopo._compile.prepare`).

The cache is numba's: ``NUMBA_CACHE_DIR`` when set, otherwise ``__pycache__``
next to the toolkit's sources (the plugin's ``ext`` folder), so it lasts
until the plugin or numba is updated.
"""

import threading

from qgis.core import Qgis, QgsApplication, QgsMessageLog, QgsTask

__all__ = ["CompileTask", "start"]

_LOG_TAG = "Indoor topology"


class CompileTask(QgsTask):
    """Background task: compile every kernel not in numba's cache yet.

    ``compiled`` ({kernel: seconds}), ``error`` and ``done`` (a
    :class:`threading.Event` set when :meth:`run` ends) stay readable after
    the task manager has deleted the finished task.
    """

    DESCRIPTION = "Indoor topology: preparing the fast kernels (once)"

    def __init__(self):
        super().__init__(self.DESCRIPTION, QgsTask.CanCancel)
        self.compiled = {}
        self.error = None
        self.done = threading.Event()

    def run(self):  # noqa: D102 (QgsTask API), runs in a worker thread
        try:
            return self._run()
        finally:
            self.done.set()

    def _run(self):
        from . import deps

        if deps.missing_dependencies():  # the algorithms say what to install
            return True
        try:
            from indoortopo import _compile

            if not _compile.cold():
                return True
            self.compiled = _compile.compile_kernels(python=deps._python(), progress=self._progress,
                                                     cancelled=self.isCanceled)
        except _compile.CancelledError:  # QGIS is closing; what was compiled stays cached
            return False
        except Exception as exc:  # never fatal: the kernels then compile on first use
            self.error = f"{type(exc).__name__}: {exc}"
            return False
        return True

    def _progress(self, fraction, message):
        self.setProgress(100.0 * fraction)
        return not self.isCanceled()

    def finished(self, result):  # noqa: D102 (QgsTask API), runs in the main thread
        if self.compiled:
            QgsMessageLog.logMessage(f"compiled {len(self.compiled)} kernels ahead of use", _LOG_TAG, Qgis.Info)
        elif self.error:
            QgsMessageLog.logMessage(f"could not compile the kernels ahead ({self.error}); they compile "
                                     "on first use", _LOG_TAG, Qgis.Warning)


def start():
    """Start a :class:`CompileTask` in QGIS's task manager and return it."""
    task = CompileTask()
    QgsApplication.taskManager().addTask(task)
    return task
