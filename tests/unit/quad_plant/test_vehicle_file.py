"""Vehicle description files: the one source of the vehicle (issue 9).

The presets in Python are loaders of the files; a file names every field with its unit and
source; a bad file is refused naming the field; a third vehicle (the OS4 thesis variant) is a
file and nothing else, and gets its own hover voltage and gains from the design.
"""
from dataclasses import fields, replace

import pytest

from quad_plant.core.params import hummingbird_params, os4_params, VehicleParams
from quad_plant.core.vehicle_file import (dump_vehicle, FIELD_UNITS, find_vehicle, load_vehicle,
                                          params_from_dump, vehicle_diff, vehicle_hash,
                                          VehicleFileError)


def test_every_field_has_a_unit():
    assert set(FIELD_UNITS) == {f.name for f in fields(VehicleParams)}


@pytest.mark.parametrize('name', ['os4', 'hummingbird', 'os4_thesis'])
def test_shipped_files_load_with_every_field_sourced(name):
    vf = load_vehicle(name)
    assert vf.path.parent.name == 'vehicles' and vf.name == name
    assert set(vf.sources) == set(FIELD_UNITS)
    assert all(s.startswith('[') for s in vf.sources.values()), vf.sources


def test_presets_are_the_files():
    assert os4_params() == load_vehicle('os4').params
    assert hummingbird_params() == load_vehicle('hummingbird').params
    assert os4_params('+').configuration == '+'


def test_third_vehicle_is_a_file_with_a_base():
    third = load_vehicle('os4_thesis').params
    base = os4_params()
    diff = {d.split(':')[0] for d in vehicle_diff(third, base)}
    assert diff == {'mass_kg', 'inertia_xx_kg_m2', 'inertia_yy_kg_m2', 'inertia_zz_kg_m2',
                    'arm_length_m'}
    assert third.mass_kg == pytest.approx(0.65)


def test_dump_round_trip_and_hash(tmp_path):
    vf = load_vehicle('hummingbird')
    text = dump_vehicle(vf)
    assert params_from_dump(text) == vf.params
    f = tmp_path / 'copy.yaml'
    f.write_text(text.replace(f'hash: {vf.hash}\n', ''))
    assert load_vehicle(f).params == vf.params
    assert vehicle_hash(vf.params) != vehicle_hash(os4_params())


@pytest.mark.parametrize('edit, message', [
    (("mass_kg: {value: 0.53, unit: 'kg'", "mass_kg: {value: 0.53, unit: 'g'"),
     "field mass_kg: unit 'g', expected 'kg'"),
    (("mass_kg: {value: 0.53,", "mass_kg: {value: -0.53,"), 'mass_kg: must be > 0'),
    (("name: os4", "name: os4\nwingspan_m: 1.0"), "unknown key(s) ['wingspan_m']"),
    (("  mass_kg:", "  mass_g: {value: 1.0, unit: g, source: '[PROP]'}\n  mass_kg:"),
     "unknown field 'mass_g'"),
    ((", source: '[SRC OS4 glob.m]'}", "}"), 'needs a source tag'),
    (("  gravity_m_s2:", "  #gravity_m_s2:"), 'missing field(s) gravity_m_s2'),
])
def test_bad_files_are_refused_naming_the_field(tmp_path, edit, message):
    text = find_vehicle('os4').read_text()
    old, new = edit
    assert old in text
    f = tmp_path / 'bad.yaml'
    f.write_text(text.replace(old, new, 1))
    with pytest.raises(VehicleFileError) as exc:
        load_vehicle(f)
    assert message in str(exc.value) and 'bad.yaml' in str(exc.value)


def test_overrides_are_validated():
    assert load_vehicle('os4', {'mass_kg': 0.7}).params == replace(os4_params(), mass_kg=0.7)
    with pytest.raises(VehicleFileError, match='mass_kg: must be > 0'):
        load_vehicle('os4', {'mass_kg': 0.0})
    with pytest.raises(VehicleFileError, match="'wheels'"):
        load_vehicle('os4', {'wheels': 4})


def test_unknown_vehicle_names_the_search_path():
    with pytest.raises(VehicleFileError, match='no file zeppelin.yaml'):
        load_vehicle('zeppelin')
