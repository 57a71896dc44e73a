"""``BearingConfig``: the typed, frozen form of ``bearing.yaml`` (issue 13).

:meth:`BearingConfig.from_params` reads and checks every key the bearing model
uses, at the boundary, with the same one-line :class:`~agb_common.params.ParamError`
(file and key) as before; :class:`~agb_plant_sim.bearing.model.GasBearing`
then takes the typed values. SI units throughout; angles in degrees as in the
file. The ``table`` section is the coefficient table's (``bearing.table``),
not the model's.
"""
from __future__ import annotations

from dataclasses import dataclass

from agb_common.params import ParamError, Params

__all__ = ["BearingConfig", "InjectorConfig", "DischargeConfig", "GridConfig", "SolverConfig", "INJECTORS"]

#: injector names in the order of every per-injector array: bottom, top, left, right
INJECTORS = ("bottom", "top", "left", "right")


@dataclass(frozen=True)
class InjectorConfig:
    """One OPEN injector (closed ones, and all of them with ``injection.enabled:
    false``, are left out). ``index`` in :data:`INJECTORS`, ``angle_deg`` from +X,
    ``supply_pressure`` [Pa] in the file's reference (absolute or gauge)."""
    index: int
    name: str
    angle_deg: float
    supply_pressure: float


@dataclass(frozen=True)
class DischargeConfig:
    """``discharge``: the Cd model (``injection.CdModel``) and its scaling.
    ``closed_voltage``, ``eu_fit_max_voltage`` [V], ``eu_reference_pressure`` [Pa]."""
    model: str
    constant: float
    closed_voltage: float
    eu_pressure_scaling: bool
    eu_reference_pressure: float
    eu_fit_max_voltage: float
    voltage_exponent: float
    eu_in_percent: bool
    scale: float


@dataclass(frozen=True)
class GridConfig:
    """``grid``: cells around and along, clustering at the orifices, symmetry."""
    n_theta: int
    n_z: int
    half: bool
    cluster_amp: float
    cluster_width: float
    subsamples: int


@dataclass(frozen=True)
class SolverConfig:
    """``solver``: Newton tolerance, iteration cap, largest bearing number."""
    tolerance: float
    max_iterations: int
    max_bearing_number: float


@dataclass(frozen=True)
class BearingConfig:
    """Everything :class:`GasBearing` reads from ``bearing.yaml``.

    Lengths [m], ``viscosity`` [Pa s], pressures [Pa], ``gas_constant``
    [J/(kg K)], ``temperature`` [K], ``bias_voltage`` [V], ``weight_share`` [N]
    along +X; ``x_pair``/``y_pair``: injector name -> sign of the differential
    voltage; ``source``: the file, for messages."""
    diameter: float
    length: float
    clearance: float
    viscosity: float
    ambient_pressure: float
    gas_constant: float
    temperature: float
    profile: str
    orifice_diameter: float
    pin_diameter: float
    feeding_length: float
    axial_position: float
    supply_pressure: float
    supply_pressure_reference: str
    enabled: bool
    injectors: tuple[InjectorConfig, ...]
    discharge: DischargeConfig
    bias_voltage: float
    x_pair: tuple[tuple[str, float], ...]
    y_pair: tuple[tuple[str, float], ...]
    weight_share: float
    grid: GridConfig
    solver: SolverConfig
    source: str = "<config>"

    @classmethod
    def from_params(cls, p: Params) -> BearingConfig:
        """Read and check ``bearing.yaml`` (keys in the order the model always read them).

        Parameters
        ----------
        p : Params
            The bearing parameter file (after overrides).

        Returns
        -------
        BearingConfig
            The typed values.
        """
        diameter = p.float("bearing.diameter", positive=True)
        length = p.float("bearing.length", positive=True)
        clearance = p.float("bearing.clearance", positive=True)
        viscosity = p.float("bearing.viscosity", positive=True)
        ambient = p.float("bearing.ambient_pressure", positive=True)
        gas_constant = p.float("bearing.gas_constant", positive=True)
        temperature = p.float("bearing.temperature", positive=True)
        inj = p.section("injection")
        profile = inj.str("profile", choices=("cylindrical", "annular"))
        d0 = inj.float("orifice_diameter", positive=True)
        di = inj.float("pin_diameter", positive=True)
        if profile == "annular" and not di / 2 < d0 / 2:
            raise ParamError(p.source, "injection.pin_diameter", "must be smaller than orifice_diameter")
        feeding_length = inj.float("feeding_length", positive=True)
        zfrac = inj.float("axial_position", lo=0.0, hi=1.0)
        ps_default = inj.float("supply_pressure", positive=True)
        ref = inj.str("supply_pressure_reference", choices=("absolute", "gauge"))
        enabled = inj.bool("enabled")
        dis = p.section("discharge")
        discharge = DischargeConfig(
            model=dis.str("model", choices=("eu", "constant", "pressure", "unity")),
            constant=dis.float("constant", nonnegative=True),
            closed_voltage=dis.float("closed_voltage", positive=True),
            eu_pressure_scaling=dis.bool("eu_pressure_scaling"),
            eu_reference_pressure=dis.float("eu_reference_pressure", positive=True),
            eu_fit_max_voltage=dis.float("eu_fit_max_voltage", positive=True),
            voltage_exponent=dis.float("voltage_exponent", 1.0, lo=1.0, hi=4.0),
            eu_in_percent=dis.bool("eu_in_percent"),
            scale=dis.float("scale", nonnegative=True))
        act = p.section("actuation")
        bias = act.float("bias_voltage")
        pairs: dict[str, tuple[tuple[str, float], ...]] = {}
        for key in ("x_pair", "y_pair"):
            sec = act.section(key)
            signs = []
            for name in sec:
                if name not in INJECTORS:
                    raise ParamError(p.source, f"actuation.{key}.{name}", f"unknown injector (use {INJECTORS})")
                signs.append((name, sec.float(name)))
            pairs[key] = tuple(signs)
        weight_share = p.float("load.weight_share")
        injectors = []
        for i, name in enumerate(INJECTORS):
            s = inj.section(f"injectors.{name}")
            if not (enabled and s.bool("open")):
                continue
            psn = s.get_any("supply_pressure", None)
            psn = ps_default if psn is None else s.float("supply_pressure", positive=True)
            injectors.append(InjectorConfig(i, name, s.float("angle_deg"), psn))
        pa_over = ambient if ref == "gauge" else 0.0
        if any(j.supply_pressure + pa_over <= ambient for j in injectors):
            raise ParamError(p.source, "injection.supply_pressure", "absolute supply pressure must exceed ambient")
        g = p.section("grid")
        half = g.bool("half")
        if half and injectors and abs(zfrac * length - length / 2) > 1e-12:
            raise ParamError(p.source, "grid.half", "mid-plane symmetry needs the orifices at mid-length")
        grid = GridConfig(n_theta=g.int("n_theta", lo=8), n_z=g.int("n_z", lo=4), half=half,
                          cluster_amp=g.float("cluster_amp", nonnegative=True),
                          cluster_width=g.float("cluster_width", positive=True),
                          subsamples=g.int("subsamples", lo=1))
        sv = p.section("solver")
        solver = SolverConfig(tolerance=sv.float("tolerance", positive=True),
                              max_iterations=sv.int("max_iterations", lo=1),
                              max_bearing_number=sv.float("max_bearing_number", positive=True))
        return cls(diameter=diameter, length=length, clearance=clearance, viscosity=viscosity,
                   ambient_pressure=ambient, gas_constant=gas_constant, temperature=temperature,
                   profile=profile, orifice_diameter=d0, pin_diameter=di, feeding_length=feeding_length,
                   axial_position=zfrac, supply_pressure=ps_default, supply_pressure_reference=ref,
                   enabled=enabled, injectors=tuple(injectors), discharge=discharge, bias_voltage=bias,
                   x_pair=pairs["x_pair"], y_pair=pairs["y_pair"], weight_share=weight_share,
                   grid=grid, solver=solver, source=p.source)
