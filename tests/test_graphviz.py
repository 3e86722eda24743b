"""The diagram drawings show the wiring the builders promise."""

from maglev_drake.output.graphviz import write_model_diagrams


def test_model_diagrams_show_their_systems(ref_cfg, tmp_path):
    paths = write_model_diagrams(ref_cfg, tmp_path)
    dots = {p.stem: p.read_text() for p in paths if p.suffix == ".dot"}
    assert set(dots) == {"mean_force_3dof", "table_force_3dof", "coupled_3dof"}
    for stem, system in (("mean_force_3dof", "mean_force"), ("table_force_3dof", "table_force"),
                         ("coupled_3dof", "coil_currents")):
        text = dots[stem]
        assert f"name={system}" in text and "name=plant" in text
        assert "applied_generalized_force" in text and "vehicle_state" in text
