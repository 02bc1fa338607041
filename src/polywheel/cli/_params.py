"""`polywheel params --template`: a commented parameter file to start a vehicle from."""

from __future__ import annotations

import ast
import inspect
from dataclasses import fields
from typing import Any

import typer

from polywheel.cli._common import guarded

__all__ = ["register", "params_command", "template_text", "UNITS"]

#: Unit of every parameter key (``section.key``); a key without one fails the template test.
UNITS: dict[str, str] = {
    "vehicle.car_body_mass": "kg", "vehicle.car_body_pitch_inertia": "kg m^2",
    "vehicle.car_body_roll_inertia": "kg m^2", "vehicle.bogie_mass": "kg",
    "vehicle.bogie_pitch_inertia": "kg m^2", "vehicle.bogie_roll_inertia": "kg m^2",
    "vehicle.wheelset_mass": "kg", "vehicle.wheelset_roll_inertia": "kg m^2",
    "vehicle.axlebox_mass": "kg (each of 8)", "vehicle.wheel_radius": "m",
    "vehicle.primary_stiffness": "N/m (per axle box)", "vehicle.primary_damping": "N s/m (per axle box)",
    "vehicle.secondary_stiffness": "N/m (per side of a bogie)",
    "vehicle.secondary_damping": "N s/m (per side of a bogie)",
    "vehicle.half_bogie_distance": "m", "vehicle.half_wheelbase": "m",
    "vehicle.primary_half_spacing": "m (lateral)", "vehicle.secondary_half_spacing": "m (lateral)",
    "vehicle.wheel_half_spacing": "m (lateral, contact points)",
    "track.rail_mass_per_length": "kg/m", "track.rail_second_moment": "m^4", "track.rail_area": "m^2",
    "track.rail_youngs_modulus": "Pa", "track.rail_shear_modulus": "Pa",
    "track.rail_shear_coefficient": "1 (Timoshenko shear coefficient)", "track.rail_density": "kg/m^3",
    "track.rail_loss_factor": "1 (structural damping of the rail modes)",
    "track.fastener_stiffness": "N/m (per fastener)", "track.fastener_damping": "N s/m (per fastener)",
    "track.fastener_spacing": "m", "track.slab_length": "m", "track.slab_width": "m",
    "track.slab_thickness": "m", "track.slab_youngs_modulus": "Pa", "track.slab_density": "kg/m^3",
    "track.mortar_thickness": "m", "track.mortar_youngs_modulus": "Pa",
    "track.mortar_stiffness": "N/m^2 (per rail, per length)", "track.mortar_damping": "N s/m^2 (per rail)",
    "track.foundation_width": "m", "track.foundation_thickness": "m", "track.foundation_youngs_modulus": "Pa",
    "track.foundation_density": "kg/m^3", "track.subgrade_stiffness": "N/m^2 (per rail)",
    "track.subgrade_damping": "N s/m^2 (per rail)",
    "contact.tread": "'worn' (LM tread) or 'conical': sets the Hertz contact constant",
    "contact.hertz_constant_override": "m/N^(2/3) (Hertz constant G of every wheel, replaces the tread's)",
    "sensor.fs": "Hz", "sensor.noise_rms": "m/s^2 RMS", "sensor.full_scale": "m/s^2",
    "sensor.anti_alias_fraction": "1 (low-pass corner as a fraction of fs)",
}


#: Sources of the keys that carry no comment in :mod:`polywheel.params` (from ``docs/physics.md``).
_MORE_SOURCES: dict[str, str] = {
    "track.rail_shear_modulus": "CHN60 rail, S&V 2020, 6878252 (docs/physics.md)",
    "track.rail_shear_coefficient": "CHN60 rail, 0.4-0.53 in S&V 2020, 6878252 (docs/physics.md)",
    "contact.tread": "worn: the paper's LMA tread, G = 3.86 R^-0.115 x 1e-8 (docs/physics.md, contact)",
    "sensor.fs": "typical axle-box accelerometer logging rate (polywheel default)",
    "sensor.noise_rms": "typical axle-box accelerometer noise (polywheel default)",
    "sensor.full_scale": "50 g, a common axle-box accelerometer range (polywheel default)",
}


def _sources() -> dict[str, str]:
    """``section.key`` -> the source comment beside the field in :mod:`polywheel.params`."""
    from polywheel import params

    out: dict[str, str] = dict(_MORE_SOURCES)
    for section, cls in params._SECTIONS.items():
        lines = inspect.getsource(cls).splitlines()
        for node in ast.parse(inspect.getsource(cls)).body[0].body:  # type: ignore[attr-defined]
            if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                text = lines[node.lineno - 1]
                if "#" in text:
                    out[f"{section}.{node.target.id}"] = text.split("#", 1)[1].strip()
    return out


def _toml_value(value: Any) -> str:
    import tomli_w

    return tomli_w.dumps({"x": value}).split("=", 1)[1].strip()


def template_text() -> str:
    """The commented TOML of every parameter at its default (which ``load_parameters`` reads back unchanged)."""
    from polywheel import params

    sources = _sources()
    defaults = params.parameters_to_dict(params.default_parameters())
    out = [
        params.PARAMETERS_MARKER,
        "# A vehicle and track for polywheel (simulate --params, calibrate --params).",
        "# Every key at its default: the seed paper's Table 1 CRH-type EMU on CRTS II slab track,",
        "# completed from the sources in docs/physics.md. SI units. Delete a key to keep",
        "# its default; change what you know of your vehicle (masses, primary suspension, wheel radius)",
        "# and your track (fastener/pad stiffness and spacing, rail section).",
    ]
    for section, cls in params._SECTIONS.items():
        out += ["", f"[{section}]"]
        for f in fields(cls):
            key = f"{section}.{f.name}"
            source = sources.get(key, "polywheel default (no published source)")
            out.append(f"# {UNITS.get(key, '?')}; {source}")
            out.append(f"{f.name} = {_toml_value(defaults[section][f.name])}")
    return "\n".join(out) + "\n"


@guarded
def params_command(
    template: bool = typer.Option(
        False, "--template", help="Print a commented parameter file (every key, its unit and source)."
    ),
) -> None:
    """Print a parameter file to start from: polywheel params --template > my-vehicle.toml."""
    if not template:
        raise ValueError("give --template (polywheel params --template > my-vehicle.toml)")
    typer.echo(template_text(), nl=False)


def register(app: typer.Typer) -> None:
    """Add the `params` command to `app`."""
    app.command("params")(params_command)
