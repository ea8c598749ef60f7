"""Vehicle description files: one YAML file per vehicle, the one source of the vehicle.

Every node that needs the vehicle (the plant, the three control layers for their design, the
executive for m g, the looping node for tau_1) reads the same file, named by one
``vehicle_file`` parameter the graph runner passes to all of them; the batch twin reads it too.
A new vehicle is a new file, nothing else.

Format (``ros2_ws/config/vehicles/os4.yaml``)::

    name: os4
    description: OS4 (EPFL, Bouabdallah), the recommended set of MODEL_SPEC section 5
    base: other.yaml            # optional: start from another file, override some fields
    fields:                     # every VehicleParams field: value, unit, source tag
      mass_kg: {value: 0.53, unit: kg, source: '[SRC OS4 glob.m]'}
      ...

Every field of :class:`quad_plant.core.params.VehicleParams` must be given (or come from the
base); its unit must be the field's unit (:data:`FIELD_UNITS`); an unknown field, a wrong unit, a
missing source tag or a value VehicleParams refuses is an error naming the field and the file.

Files are found by name (``os4``, ``os4.yaml``) on the search path: ``$QUAD_VEHICLE_PATH``
(colon-separated folders), the source tree's ``ros2_ws/config/vehicles``, then
``<prefix>/share/quad_plant/vehicles`` for each prefix of ``$AMENT_PREFIX_PATH`` and
``sys.prefix`` (an installed package); a path with a folder is taken as given.

Pure Python (yaml); never imports ROS.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
import hashlib
import math
import os
from pathlib import Path
import sys
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import yaml

from .params import VehicleParams

__all__ = ['FIELD_UNITS', 'VehicleFileError', 'VehicleFile', 'load_vehicle', 'find_vehicle',
           'vehicle_search_path', 'vehicle_hash', 'vehicle_diff', 'dump_vehicle',
           'parse_vehicle_text', 'DEFAULT_VEHICLE']

#: The vehicle flown when nothing else is named.
DEFAULT_VEHICLE = 'os4'

#: The unit of every VehicleParams field as written in a vehicle file.
FIELD_UNITS: Dict[str, str] = {
    'mass_kg': 'kg', 'arm_length_m': 'm', 'inertia_xx_kg_m2': 'kg m^2',
    'inertia_yy_kg_m2': 'kg m^2', 'inertia_zz_kg_m2': 'kg m^2', 'n_blades': '-',
    'rotor_radius_m': 'm', 'chord_m': 'm', 'theta0_rad': 'rad', 'theta_tw_rad': 'rad',
    'lift_slope_per_rad': '1/rad', 'profile_drag_coeff': '-', 'air_density_kg_m3': 'kg/m^3',
    'body_drag_coeff': '-', 'body_area_m2': 'm^2', 'rotor_inertia_kg_m2': 'kg m^2',
    'motor_km_nm_per_a': 'N m/A', 'motor_resistance_ohm': 'Ohm', 'gear_ratio': '-',
    'gear_efficiency': '-', 'u_max_v': 'V', 'rotor_height_m': 'm', 'gravity_m_s2': 'm/s^2',
    'configuration': '-',
}


class VehicleFileError(ValueError):
    """A vehicle file is missing or invalid; the message names the file and the field."""


@dataclass(frozen=True)
class VehicleFile:
    """A loaded vehicle file.

    Attributes:
        name: the vehicle's name.
        params: the validated VehicleParams.
        path: the file it came from.
        sources: field -> source tag.
        description: free text.
    """

    name: str
    params: VehicleParams
    path: Path
    sources: Dict[str, str]
    description: str = ''

    @property
    def hash(self) -> str:
        return vehicle_hash(self.params)


def _source_tree_dir() -> Path:
    return Path(__file__).resolve().parents[3] / 'ros2_ws' / 'config' / 'vehicles'


def vehicle_search_path() -> List[Path]:
    """The folders searched for a vehicle file by name, in order."""
    out: List[Path] = []
    env = os.environ.get('QUAD_VEHICLE_PATH', '')
    out += [Path(p) for p in env.split(os.pathsep) if p]
    out.append(_source_tree_dir())
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    out += [Path(p) / 'share' / 'quad_plant' / 'vehicles' for p in prefixes]
    return out


def find_vehicle(name_or_path: Union[str, Path]) -> Path:
    """The file of a vehicle name (``os4``) or path.

    Raises:
        VehicleFileError: not found (the message lists where it looked).
    """
    s = str(name_or_path) or DEFAULT_VEHICLE
    p = Path(s).expanduser()
    if p.is_file():
        return p.resolve()
    if p.parent != Path('.') or p.is_absolute():
        raise VehicleFileError(f'vehicle file {s}: no such file')
    names = [p.name] if p.suffix in ('.yaml', '.yml') else [f'{p.name}.yaml', p.name]
    looked = vehicle_search_path()
    for d in looked:
        for n in names:
            if (d / n).is_file():
                return (d / n).resolve()
    raise VehicleFileError(f'vehicle {s!r}: no file {names[0]} in '
                           f'{", ".join(str(d) for d in looked)}')


def _field_types() -> Dict[str, Any]:
    return {f.name: f.type for f in fields(VehicleParams)}


def parse_vehicle_text(text: str, source: str, base_dir: Optional[Path] = None,
                       _depth: int = 0) -> Tuple[str, str, Dict[str, Any], Dict[str, str]]:
    """Parse a vehicle file's text: (name, description, field values, field sources).

    Raises:
        VehicleFileError: YAML errors, unknown keys or fields, a wrong unit, a missing value
            or source tag, a base that cannot be loaded.
    """
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise VehicleFileError(f'{source}: not valid YAML: {exc}') from None
    if not isinstance(doc, dict):
        raise VehicleFileError(f'{source}: needs a mapping with name and fields')
    unknown = set(doc) - {'name', 'description', 'base', 'fields', 'hash'}
    if unknown:
        raise VehicleFileError(f'{source}: unknown key(s) {sorted(unknown)} (name, '
                               'description, base, fields, hash)')
    values: Dict[str, Any] = {}
    sources: Dict[str, str] = {}
    if doc.get('base'):
        if _depth > 4:
            raise VehicleFileError(f'{source}: base files nest too deep')
        base = doc['base']
        bp = Path(base)
        if not bp.is_absolute() and base_dir is not None and (base_dir / bp).is_file():
            bp = base_dir / bp
        path = find_vehicle(bp)
        _, _, values, sources = parse_vehicle_text(path.read_text(), str(path), path.parent,
                                                   _depth + 1)
    name = str(doc.get('name') or Path(source).stem)
    entries = doc.get('fields') or {}
    if not isinstance(entries, dict):
        raise VehicleFileError(f'{source}: fields must be a mapping field -> '
                               '{value, unit, source}')
    types = _field_types()
    for key, entry in entries.items():
        if key not in types:
            raise VehicleFileError(f'{source}: unknown field {key!r} (VehicleParams has '
                                   f'{", ".join(types)})')
        if not isinstance(entry, dict) or 'value' not in entry:
            raise VehicleFileError(f'{source}: field {key}: needs {{value, unit, source}}')
        extra = set(entry) - {'value', 'unit', 'source'}
        if extra:
            raise VehicleFileError(f'{source}: field {key}: unknown key(s) {sorted(extra)}')
        unit = str(entry.get('unit', ''))
        if unit != FIELD_UNITS[key]:
            raise VehicleFileError(f'{source}: field {key}: unit {unit!r}, expected '
                                   f'{FIELD_UNITS[key]!r}')
        tag = str(entry.get('source', '')).strip()
        if not tag:
            raise VehicleFileError(f'{source}: field {key}: needs a source tag ([SRC], [DER], '
                                   '[PROP] ...)')
        value = entry['value']
        if key == 'configuration':
            value = str(value)
        elif key == 'n_blades':
            if isinstance(value, bool) or not isinstance(value, int):
                raise VehicleFileError(f'{source}: field {key}: must be an integer')
        else:
            if isinstance(value, str):      # YAML 1.1 reads 3e-6 (no '.') as a string
                try:
                    value = float(value)
                except ValueError:
                    pass
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise VehicleFileError(f'{source}: field {key}: must be a number, got '
                                       f'{value!r}')
            value = float(value)
        values[key] = value
        sources[key] = tag
    return name, str(doc.get('description', '')), values, sources


def load_vehicle(name_or_path: Union[str, Path, None] = None,
                 overrides: Optional[Dict[str, Any]] = None) -> VehicleFile:
    """Load and validate a vehicle file (by name on the search path, or a path).

    Args:
        name_or_path: 'os4', 'hummingbird', a path; None or '': the default vehicle.
        overrides: field -> value applied on top (e.g. the graph file's vehicle block); each
            is validated like the file's own values and tagged '[override]'.

    Raises:
        VehicleFileError: not found, invalid, or VehicleParams refuses a value (the message
            names the field and the file).
    """
    path = find_vehicle(name_or_path or DEFAULT_VEHICLE)
    text = path.read_text()
    name, desc, values, sources = parse_vehicle_text(text, str(path), path.parent)
    written_hash = (yaml.safe_load(text) or {}).get('hash')
    for key, value in (overrides or {}).items():
        if key not in FIELD_UNITS:
            raise VehicleFileError(f'vehicle override {key!r}: not a VehicleParams field')
        values[key] = value if key in ('configuration', 'n_blades') else float(value)
        sources[key] = '[override]'
    missing = [f for f in FIELD_UNITS if f not in values]
    if missing:
        raise VehicleFileError(f'{path}: missing field(s) {", ".join(missing)}')
    try:
        params = VehicleParams(**values)
    except ValueError as exc:
        raise VehicleFileError(f'{path}: {exc}') from None
    if written_hash is not None and not overrides and str(written_hash) != vehicle_hash(params):
        raise VehicleFileError(f'{path}: its fields do not match its hash {written_hash} '
                               '(edited after it was written? remove the hash line)')
    return VehicleFile(name, params, path, sources, desc)


def vehicle_hash(params: VehicleParams) -> str:
    """A short content hash of the parameters (every field, exact floats)."""
    return hashlib.sha256(repr(params).encode()).hexdigest()[:16]


def vehicle_diff(a: VehicleParams, b: VehicleParams, rtol: float = 0.0) -> List[str]:
    """The fields that differ, as 'field: a vs b'."""
    out = []
    for f in fields(VehicleParams):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        same = va == vb if not isinstance(va, float) else \
            math.isclose(va, vb, rel_tol=rtol, abs_tol=0.0)
        if not same:
            out.append(f'{f.name}: {va!r} vs {vb!r}')
    return out


def dump_vehicle(vf: Union[VehicleFile, VehicleParams], name: str = '',
                 sources: Optional[Dict[str, str]] = None) -> str:
    """A complete vehicle file (no base) of a loaded vehicle: what the plant publishes on its
    latched ``vehicle`` topic and what the graph runner writes next to the bag."""
    if isinstance(vf, VehicleFile):
        params, name, sources, desc = vf.params, vf.name, vf.sources, vf.description
    else:
        params, desc = vf, ''
        sources = sources or {}
    lines = [f'name: {name or "vehicle"}', f'hash: {vehicle_hash(params)}']
    if desc:
        lines.append(f'description: {yaml.safe_dump(desc, default_style=None).strip()}')
    lines.append('fields:')
    for f in fields(VehicleParams):
        v = getattr(params, f.name)
        val = yaml_number(v) if not isinstance(v, str) else f"'{v}'"
        src = (sources or {}).get(f.name, '[unknown]').replace("'", "''")
        lines.append(f"  {f.name}: {{value: {val}, unit: '{FIELD_UNITS[f.name]}', "
                     f"source: '{src}'}}")
    return '\n'.join(lines) + '\n'


def yaml_number(v: Any) -> str:
    """A number as YAML reads it back exactly (repr, with a '.' before an exponent)."""
    r = repr(v)
    if isinstance(v, float) and 'e' in r and '.' not in r.split('e')[0]:
        m, e = r.split('e')
        r = f'{m}.0e{e}'
    return r


def params_from_dump(text: str) -> VehicleParams:
    """The VehicleParams of a :func:`dump_vehicle` text (the plant's ``vehicle`` topic)."""
    _, _, values, _ = parse_vehicle_text(text, 'vehicle topic')
    return VehicleParams(**values)


def load_params(name_or_path: Union[str, Path, None] = None) -> VehicleParams:
    """Shorthand: the VehicleParams of a vehicle file."""
    return load_vehicle(name_or_path).params


def _check_all(paths: Sequence[Path]) -> None:  # pragma: no cover - a CLI helper
    for p in paths:
        vf = load_vehicle(p)
        print(f'{p}: {vf.name} OK (hash {vf.hash})')


if __name__ == '__main__':  # pragma: no cover
    _check_all([Path(a) for a in sys.argv[1:]])
