"""The Processing algorithms of the Indoor topology provider (one class each)."""

from .alternatives import AlternativesAlgorithm
from .autocorrelation import AutocorrelationAlgorithm
from .building import BuildingHotspotsAlgorithm, BuildingRoomsAlgorithm, BuildingRouteAlgorithm
from .components import ComponentsAlgorithm
from .evaluate import EvaluateAlgorithm
from .guidance import GuidanceAlgorithm
from .hotspots import HotspotsAlgorithm
from .pyramid import PyramidAlgorithm
from .rooms import RoomsAlgorithm
from .tree import TreeAlgorithm

__all__ = ["ALGORITHMS", "RoomsAlgorithm", "PyramidAlgorithm", "ComponentsAlgorithm",
           "TreeAlgorithm", "EvaluateAlgorithm", "HotspotsAlgorithm", "AutocorrelationAlgorithm",
           "GuidanceAlgorithm", "BuildingRoomsAlgorithm", "BuildingRouteAlgorithm",
           "AlternativesAlgorithm", "BuildingHotspotsAlgorithm"]

#: Algorithm classes the provider registers, in toolbox order.
ALGORITHMS = (RoomsAlgorithm, TreeAlgorithm, PyramidAlgorithm, ComponentsAlgorithm,
              EvaluateAlgorithm, HotspotsAlgorithm, AutocorrelationAlgorithm, GuidanceAlgorithm,
              BuildingRoomsAlgorithm, BuildingRouteAlgorithm, BuildingHotspotsAlgorithm,
              AlternativesAlgorithm)
