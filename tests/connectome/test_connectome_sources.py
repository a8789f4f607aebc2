"""The connectome-source and table-layout registries: a toy source or layout registered here is loadable and
listed, through the same functions training and `decentral connectome` use."""

import shutil

import pytest

from decentral.config import ConnectomeConfig
from decentral.connectome import synthetic_connectome, write_synthetic_connectome
from decentral.connectome.sources import (CONNECTOME_SOURCES, ConnectomeRequest, formats_markdown, open_connectome,
                                          register_connectome_source, source_for)
from decentral.connectome.tables import TABLE_LAYOUTS, TableLayout, register_table_layout
from decentral.controller.build import load_wiring
from decentral.errors import UserError


@pytest.fixture
def registries():
    """Whatever a test registers is gone afterwards."""
    sources, layouts = dict(CONNECTOME_SOURCES), dict(TABLE_LAYOUTS)
    yield
    for registry, saved in ((CONNECTOME_SOURCES, sources), (TABLE_LAYOUTS, layouts)):
        registry.clear()
        registry.update(saved)


def test_a_registered_source_loads_by_name_and_by_the_values_it_claims(registries):
    asked = []

    @register_connectome_source("toy", summary="a toy generator for this test", claims=lambda v: v.startswith("toy:"))
    def toy(request: ConnectomeRequest):
        asked.append(request.source)
        return synthetic_connectome(seed=3, min_weight=request.min_weight)

    assert source_for("toy").name == "toy" and source_for("toy:seed3").name == "toy"
    wiring = load_wiring(ConnectomeConfig(source="toy"))  # what training calls
    assert set(wiring.joints) == {"hip_0", "knee_0", "hip_1", "knee_1"}
    assert open_connectome(ConnectomeRequest("toy:seed3", min_weight=5)).n_edges > 0
    assert asked == ["toy", "toy:seed3"]
    assert "- `toy`: a toy generator for this test" in formats_markdown()
    with pytest.raises(ValueError, match="registered twice"):
        register_connectome_source("toy", summary="again")(toy)


def test_a_registered_table_layout_is_found_by_its_file_names_and_listed(registries, tmp_path):
    write_synthetic_connectome(tmp_path / "synth", seed=0)
    export = tmp_path / "flywire"
    export.mkdir()
    for old, new in (("neurons", "fw_cells"), ("connections", "fw_synapses"), ("roi-connections", "fw_roi_synapses")):
        shutil.copy(tmp_path / "synth" / f"{old}.csv", export / f"{new}.csv")
    with pytest.raises(UserError, match="no neurons table"):
        open_connectome(ConnectomeRequest(str(export)))  # not recognised before the layout is registered

    register_table_layout(TableLayout("toy FlyWire layout", summary="this test's file names",
                                      names={"neurons": ("fw_cells",), "edges": ("fw_synapses",),
                                             "roi_edges": ("fw_roi_synapses",)}))
    loaded = open_connectome(ConnectomeRequest(str(export)))
    reference = synthetic_connectome(seed=0)
    assert loaded.layout == "toy FlyWire layout"
    assert (loaded.n_neurons, loaded.n_edges) == (reference.n_neurons, reference.n_edges)
    assert "| toy FlyWire layout | `fw_cells` | `fw_synapses` | `fw_roi_synapses` | this test's file names |" \
        in formats_markdown()


def test_an_unknown_value_names_the_sources():
    with pytest.raises(UserError, match=r"`connectome.source` no/such/dir: no such file or directory .*`synthetic`"):
        source_for("no/such/dir")
    with pytest.raises(UserError, match="--neurons/--edges/--roi-edges need --source"):
        open_connectome(ConnectomeRequest("synthetic", neurons="x.csv"))
