"""Airframe data: mass, geometry, aerodynamic and propulsion coefficients, control limits.

One YAML file per airframe in ``sim/airframes/`` (each value group cites its source), read by
:func:`load_airframe` into a frozen :class:`Airframe`. Coefficients follow Beard & McLain,
"Small Unmanned Aircraft" (2012, and the 2nd-edition supplement): angles in rad, rates made
non-dimensional with b/(2 Va) and c/(2 Va), deflections in rad, throttle 0..1.

Sign conventions of the deflections (the book's): positive ``delta_e`` (trailing edge down)
pitches the nose down (C_m_delta_e < 0); positive ``delta_a`` rolls right wing down
(C_ell_delta_a > 0); positive ``delta_r`` yaws the nose left (C_n_delta_r < 0).

Two propulsion models:

* ``motor`` -- the 2nd-edition DC motor + propeller model (McLain's addendum): motor KV,
  resistance, no-load current, battery voltage ``V_max * delta_t``, thrust and torque
  coefficients quadratic in the advance ratio. Used by the Aerosonde.
* ``simple`` -- the 1st-edition model: thrust ``0.5 rho S_prop C_prop ((k_motor delta_t)^2 -
  Va^2)``, torque ``-k_T_p (k_Omega delta_t)^2``. Used by the Zagi (the book gives no motor data).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import yaml

AIRFRAME_DIR = Path(__file__).resolve().parent / "airframes"


class AirframeError(ValueError):
    """A missing, unknown or invalid airframe file or field; the message says which."""


@dataclass(frozen=True)
class MotorProp:
    """2nd-edition motor/propeller model (Beard & McLain supplement, ch. 4)."""

    D_prop_m: float
    KV_rpm_per_volt: float
    R_motor_ohm: float
    i0_A: float
    V_max_V: float
    C_T_0: float
    C_T_1: float
    C_T_2: float
    C_Q_0: float
    C_Q_1: float
    C_Q_2: float

    @property
    def KV_Vs_per_rad(self) -> float:
        """Back-EMF constant in V s/rad (= torque constant K_Q in N m/A)."""
        return 60.0 / (2.0 * math.pi * self.KV_rpm_per_volt)


@dataclass(frozen=True)
class SimpleProp:
    """1st-edition propeller model (Beard & McLain 2012, eq. 4.18-4.19)."""

    S_prop_m2: float
    C_prop: float
    k_motor_mps: float
    k_T_p: float
    k_Omega: float


@dataclass(frozen=True)
class Airframe:
    name: str
    description: str
    nominal_airspeed_mps: float
    sources: dict[str, str]
    # mass and inertia
    mass_kg: float
    Jx_kgm2: float
    Jy_kgm2: float
    Jz_kgm2: float
    Jxz_kgm2: float
    # geometry
    S_wing_m2: float
    b_m: float
    c_m: float
    e_oswald: float
    # longitudinal aerodynamics
    C_L_0: float
    C_L_alpha: float
    C_L_q: float
    C_L_delta_e: float
    C_D_0: float
    C_D_alpha: float
    C_D_p: float
    C_D_q: float
    C_D_delta_e: float
    C_m_0: float
    C_m_alpha: float
    C_m_q: float
    C_m_delta_e: float
    M_stall: float
    alpha0_rad: float
    # lateral aerodynamics
    C_Y_0: float
    C_Y_beta: float
    C_Y_p: float
    C_Y_r: float
    C_Y_delta_a: float
    C_Y_delta_r: float
    C_ell_0: float
    C_ell_beta: float
    C_ell_p: float
    C_ell_r: float
    C_ell_delta_a: float
    C_ell_delta_r: float
    C_n_0: float
    C_n_beta: float
    C_n_p: float
    C_n_r: float
    C_n_delta_a: float
    C_n_delta_r: float
    # propulsion
    propulsion: MotorProp | SimpleProp
    # control limits (normalised command 1.0 = this deflection)
    aileron_max_rad: float
    elevator_max_rad: float
    rudder_max_rad: float  # 0: no rudder
    elevon_max_rad: float  # > 0: elevons, each surface limited to this (de +- da)

    @property
    def has_rudder(self) -> bool:
        return self.rudder_max_rad > 0.0

    @property
    def has_elevons(self) -> bool:
        return self.elevon_max_rad > 0.0

    @property
    def aspect_ratio(self) -> float:
        return self.b_m**2 / self.S_wing_m2


# YAML groups -> the Airframe fields they hold (the file's layout, checked on load)
_GROUPS: dict[str, tuple[str, ...]] = {
    "mass": ("mass_kg", "Jx_kgm2", "Jy_kgm2", "Jz_kgm2", "Jxz_kgm2"),
    "geometry": ("S_wing_m2", "b_m", "c_m", "e_oswald"),
    "longitudinal": (
        "C_L_0", "C_L_alpha", "C_L_q", "C_L_delta_e", "C_D_0", "C_D_alpha", "C_D_p", "C_D_q",
        "C_D_delta_e", "C_m_0", "C_m_alpha", "C_m_q", "C_m_delta_e", "M_stall", "alpha0_rad",
    ),
    "lateral": (
        "C_Y_0", "C_Y_beta", "C_Y_p", "C_Y_r", "C_Y_delta_a", "C_Y_delta_r",
        "C_ell_0", "C_ell_beta", "C_ell_p", "C_ell_r", "C_ell_delta_a", "C_ell_delta_r",
        "C_n_0", "C_n_beta", "C_n_p", "C_n_r", "C_n_delta_a", "C_n_delta_r",
    ),
    "controls": ("aileron_max_rad", "elevator_max_rad", "rudder_max_rad", "elevon_max_rad"),
}
_PROP_MODELS: dict[str, type[MotorProp] | type[SimpleProp]] = {
    "motor": MotorProp,
    "simple": SimpleProp,
}
_POSITIVE = {
    "mass_kg", "Jx_kgm2", "Jy_kgm2", "Jz_kgm2", "S_wing_m2", "b_m", "c_m", "e_oswald",
    "M_stall", "alpha0_rad", "aileron_max_rad", "elevator_max_rad", "nominal_airspeed_mps",
    "D_prop_m", "KV_rpm_per_volt", "R_motor_ohm", "V_max_V", "S_prop_m2", "C_prop",
    "k_motor_mps",
}
_NON_NEGATIVE = {"rudder_max_rad", "elevon_max_rad", "i0_A", "C_Q_0"}
_TOP = ("name", "description", "nominal_airspeed_mps", *_GROUPS, "propulsion")


def available_airframes() -> list[str]:
    """Names of the airframes shipped in ``sim/airframes/``."""
    return sorted(p.stem for p in AIRFRAME_DIR.glob("*.yaml"))


def load_airframe(name_or_path: str | Path) -> Airframe:
    """The airframe called `name_or_path` (a shipped name such as ``zagi``) or in that file."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        if str(name_or_path) not in available_airframes():
            known = ", ".join(available_airframes())
            raise AirframeError(f"unknown airframe {str(name_or_path)!r}; known: {known}")
        path = AIRFRAME_DIR / f"{name_or_path}.yaml"
    if not path.is_file():
        raise AirframeError(f"{path}: airframe file not found")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise AirframeError(f"{path}: not valid YAML ({exc})") from exc
    return airframe_from_mapping(data, str(path))


def _number(src: str, where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise AirframeError(f"{src}: {where}: {value!r} is not a finite number")
    return float(value)


def _group(src: str, data: dict[str, object], group: str, names: tuple[str, ...]) -> dict[str, Any]:
    section = data.get(group)
    if not isinstance(section, dict):
        raise AirframeError(f"{src}: {group}: missing or not a mapping")
    section = dict(section)
    source = section.pop("source", None)
    if not isinstance(source, str) or not source.strip():
        raise AirframeError(f"{src}: {group}.source: every value group must cite its source")
    unknown = sorted(set(section) - set(names))
    if unknown:
        raise AirframeError(f"{src}: {group}: unknown field(s) {', '.join(unknown)}")
    out: dict[str, Any] = {"_source": source}
    for name in names:
        if name not in section:
            raise AirframeError(f"{src}: {group}.{name}: missing")
        value = _number(src, f"{group}.{name}", section[name])
        if name in _POSITIVE and value <= 0.0:
            raise AirframeError(f"{src}: {group}.{name}: {value} must be > 0")
        if name in _NON_NEGATIVE and value < 0.0:
            raise AirframeError(f"{src}: {group}.{name}: {value} must be >= 0")
        out[name] = value
    return out


def airframe_from_mapping(data: object, src: str = "<mapping>") -> Airframe:
    """Validate a parsed airframe file; every error names the file and the field."""
    if not isinstance(data, dict):
        raise AirframeError(f"{src}: top level must be a mapping")
    unknown = sorted(set(data) - set(_TOP))
    if unknown:
        raise AirframeError(f"{src}: unknown top-level key(s) {', '.join(unknown)}")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise AirframeError(f"{src}: name: missing or not a string")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise AirframeError(f"{src}: description: not a string")
    if "nominal_airspeed_mps" not in data:
        raise AirframeError(f"{src}: nominal_airspeed_mps: missing")
    nominal = _number(src, "nominal_airspeed_mps", data["nominal_airspeed_mps"])
    if nominal <= 0.0:
        raise AirframeError(f"{src}: nominal_airspeed_mps: {nominal} must be > 0")

    values: dict[str, Any] = {}
    sources: dict[str, str] = {}
    for group, names in _GROUPS.items():
        got = _group(src, data, group, names)
        sources[group] = got.pop("_source")
        values.update(got)

    prop = data.get("propulsion")
    if not isinstance(prop, dict):
        raise AirframeError(f"{src}: propulsion: missing or not a mapping")
    prop = dict(prop)
    model = prop.pop("model", None)
    if model not in _PROP_MODELS:
        raise AirframeError(
            f"{src}: propulsion.model: {model!r} is not one of {', '.join(_PROP_MODELS)}"
        )
    cls = _PROP_MODELS[model]
    got = _group(src, {"propulsion": prop}, "propulsion", tuple(f.name for f in fields(cls)))
    sources["propulsion"] = got.pop("_source")
    propulsion = cls(**got)

    if values["Jx_kgm2"] * values["Jz_kgm2"] <= values["Jxz_kgm2"] ** 2:
        raise AirframeError(f"{src}: mass: Jx*Jz - Jxz^2 must be > 0")
    return Airframe(
        name=name,
        description=description,
        nominal_airspeed_mps=nominal,
        sources=sources,
        propulsion=propulsion,
        **values,
    )
