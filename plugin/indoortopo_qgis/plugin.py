"""The plugin object QGIS keeps: registers the Processing provider."""

from qgis.core import QgsApplication

from .provider import IndoorTopoProvider

__all__ = ["IndoorTopoPlugin"]


class IndoorTopoPlugin:
    """Adds the *Indoor topology* provider to the Processing toolbox.

    ``initProcessing`` is what ``qgis_process`` calls (it never calls
    ``initGui``); the desktop calls ``initGui``, which registers the provider
    once too.  Registering it also starts the background task that compiles
    the toolkit's kernels (:mod:`.warmup`), so that the first algorithm run
    finds them compiled.
    """

    def __init__(self, iface):
        self.iface = iface
        self.provider = None
        self.compile_task = None

    def initProcessing(self):  # noqa: N802 (QGIS API name)
        if self.provider is None:
            self.provider = IndoorTopoProvider()
            QgsApplication.processingRegistry().addProvider(self.provider)
        if self.compile_task is None:
            from . import warmup

            self.compile_task = warmup.start()

    def initGui(self):  # noqa: N802 (QGIS API name)
        self.initProcessing()

    def unload(self):
        task, self.compile_task = self.compile_task, None
        if task is not None:
            try:
                task.cancel()
            except RuntimeError:  # the task manager has deleted the finished task already
                pass
        if self.provider is not None:
            QgsApplication.processingRegistry().removeProvider(self.provider)
            self.provider = None
