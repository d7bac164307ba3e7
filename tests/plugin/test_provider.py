"""The provider, its algorithms and the plugin life cycle inside QGIS."""

import pytest
from qgis.core import QgsApplication

ALG_IDS = ("indoortopo:rooms", "indoortopo:tree", "indoortopo:pyramid",
           "indoortopo:components", "indoortopo:evaluate", "indoortopo:route",
           "indoortopo:hotspots", "indoortopo:autocorrelation",
           "indoortopo:train_room_classifier", "indoortopo:predict_rooms",
           "indoortopo:guidance", "indoortopo:building_rooms", "indoortopo:building_route",
           "indoortopo:building_hotspots", "indoortopo:alternatives")


def test_provider_registered_with_all_algorithms(plugin):
    provider = QgsApplication.processingRegistry().providerById("indoortopo")
    assert provider.name() == "Indoor topology"
    assert sorted(a.id() for a in provider.algorithms()) == sorted(ALG_IDS)
    assert not provider.icon().isNull()


@pytest.mark.parametrize("alg_id", ALG_IDS)
def test_algorithm_metadata(plugin, alg_id):
    alg = QgsApplication.processingRegistry().algorithmById(alg_id)
    assert alg is not None
    groups = {"floorplan": "Floorplan analysis", "positioning": "Wi-Fi positioning"}
    assert groups.get(alg.groupId()) == alg.group()
    assert len(alg.shortHelpString()) > 100
    assert alg.displayName()


@pytest.mark.parametrize("alg_id", ALG_IDS[:4])
def test_floorplan_algorithms_share_input_parameters(plugin, alg_id):
    alg = QgsApplication.processingRegistry().algorithmById(alg_id)
    names = [p.name() for p in alg.parameterDefinitions()]
    assert names[:5] == ["INPUT", "BAND", "FREE_THRESHOLD", "INVERT", "PIXEL_SIZE"]
    optional = {p.name() for p in alg.parameterDefinitions()
                if p.flags() & p.FlagOptional}
    assert {"BAND", "FREE_THRESHOLD", "PIXEL_SIZE"} <= optional


def test_output_parameters(plugin):
    reg = QgsApplication.processingRegistry()
    def outs(alg_id):
        return {p.name(): p.type() for p in reg.algorithmById(alg_id).destinationParameterDefinitions()}
    assert outs("indoortopo:rooms") == {"ROOMS": "sink", "DOORS": "sink", "ADJACENCY": "sink",
                                        "LABELS": "rasterDestination"}
    assert outs("indoortopo:tree") == {"NODES": "sink", "LINKS": "sink", "GRAPH": "fileDestination"}
    assert outs("indoortopo:pyramid") == {"HEIGHT": "rasterDestination",
                                          "DEGREE": "rasterDestination"}
    assert outs("indoortopo:components") == {"OUTPUT": "sink"}
    assert outs("indoortopo:evaluate") == {"OUTPUT": "sink"}


def test_unload_removes_and_initgui_restores_provider(plugin):
    reg = QgsApplication.processingRegistry()
    plugin.unload()
    assert reg.providerById("indoortopo") is None
    plugin.initGui()
    assert reg.providerById("indoortopo") is not None
    plugin.initGui()  # idempotent: still one provider
    assert [p.id() for p in reg.providers()].count("indoortopo") == 1
