"""Coefficient tables over speed (and supply pressure, bias voltage, injector
layout), computed once and cached on disk.

For every combination the journal equilibrium under the load is found
(Newton-Raphson, warm-started from the previous speed) and K, D (at
``whirl_ratio`` x speed) and B* are evaluated there. The cache file is keyed
by a hash of every parameter of the bearing file (after overrides), the table
axes, the load, the whirl ratio and ``TABLE_VERSION``; it lives in
``$AGB_CACHE_DIR``, else ``table.cache_dir`` of bearing.yaml, else
``~/.cache/agb``.

    tab = coefficient_table(load("bearing"), speeds_rpm=[...])
    K, D, B = tab.at(rpm=8000)            # interpolated in speed
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from numpy.typing import ArrayLike

from agb_common.params import Params

from .equilibrium import EquilibriumError
from .model import INJECTORS, GasBearing, rpm_to_rad

__all__ = ["coefficient_table", "CoefficientTable", "LAYOUTS", "cache_dir", "TABLE_VERSION"]

TABLE_VERSION = "1"
#: named injector layouts (open injectors)
LAYOUTS = {"four": INJECTORS, "bottom": ("bottom",), "vertical": ("bottom", "top"),
           "horizontal": ("left", "right")}
FIELDS = ("eX", "eY", "FX", "FY", "flow", "K", "D", "B", "B_injector", "ok")


def cache_dir(params: Params | None = None) -> Path:
    env = os.environ.get("AGB_CACHE_DIR")
    if env:
        return Path(env)
    if params is not None:
        v = params.get_any("table.cache_dir", None)
        if v:
            return Path(str(v)).expanduser()
    return Path.home() / ".cache" / "agb"


@dataclass
class CoefficientTable:
    """Arrays indexed [pressure, bias, layout, speed, ...]."""
    speeds_rpm: np.ndarray
    pressures: np.ndarray
    biases: np.ndarray
    layouts: tuple[str, ...]
    load: np.ndarray
    whirl_ratio: float
    data: dict[str, np.ndarray]
    key: str
    path: Path | None = None
    from_cache: bool = False

    def __getattr__(self, name: str) -> np.ndarray:
        d: dict[str, np.ndarray] | None = self.__dict__.get("data")
        if d is not None and name in d:
            return d[name]
        raise AttributeError(name)

    def at(self, rpm: float, ip: int = 0, ib: int = 0, il: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K, D, B) linearly interpolated in speed for the given axis indices."""
        s = self.speeds_rpm
        out = []
        for f in ("K", "D", "B"):
            a = self.data[f][ip, ib, il]
            flat = a.reshape(len(s), -1)
            out.append(np.array([np.interp(rpm, s, flat[:, j]) for j in range(flat.shape[1])]).reshape(2, 2))
        return out[0], out[1], out[2]

    def to_dict(self) -> dict[str, Any]:
        d = dict(key=self.key, path=str(self.path) if self.path else None, from_cache=self.from_cache,
                 speeds_rpm=self.speeds_rpm, supply_pressures=self.pressures, bias_voltages=self.biases,
                 layouts=list(self.layouts), load=self.load, whirl_ratio=self.whirl_ratio)
        d.update({k: v for k, v in self.data.items()})
        return d


_Progress = Callable[[int, int, str], None]


def _progress_printer(stream: TextIO | None = None) -> _Progress:
    stream = stream or sys.stderr
    t0 = time.perf_counter()

    def show(i: int, n: int, label: str) -> None:
        el = time.perf_counter() - t0
        eta = el / i * (n - i) if i else 0.0
        bar = "#" * int(30 * i / n)
        stream.write(f"\rbearing table [{bar:<30}] {i}/{n} {label}  {el:5.1f}s eta {eta:5.1f}s")
        if i == n:
            stream.write("\n")
        stream.flush()
    return show


def _key(params: Params, axes: dict[str, Any]) -> str:
    blob = json.dumps({"params": params.digest(), "axes": axes, "version": TABLE_VERSION},
                      sort_keys=True, default=repr).encode()
    return hashlib.sha256(blob).hexdigest()[:20]


def coefficient_table(params: Params, speeds_rpm: ArrayLike | None = None, supply_pressures: ArrayLike | None = None,
                      bias_voltages: ArrayLike | None = None, layouts: Iterable[str] | None = None,
                      load: ArrayLike | None = None, whirl_ratio: float | None = None,
                      progress: bool | _Progress = True, refresh: bool = False,
                      use_cache: bool = True) -> CoefficientTable:
    """Compute (or load from cache) the coefficient table. ``progress``: True
    (bar on stderr), False, or a callable ``(i, n, label)``."""
    speeds = np.asarray(speeds_rpm if speeds_rpm is not None else params.floats("table.speeds_rpm"), float)
    ps = np.asarray(supply_pressures if supply_pressures is not None
                    else [params.float("injection.supply_pressure")], float)
    bv = np.asarray(bias_voltages if bias_voltages is not None
                    else [params.float("actuation.bias_voltage")], float)
    lays = tuple(layouts) if layouts is not None else ("config",)
    for l in lays:
        if l != "config" and l not in LAYOUTS:
            raise ValueError(f"unknown layout {l!r}; use one of {sorted(LAYOUTS)} or 'config'")
    Wl = np.asarray(load if load is not None else [params.float("load.weight_share"), 0.0], float)
    wr = float(whirl_ratio if whirl_ratio is not None else params.float("table.whirl_ratio"))
    axes = dict(speeds=speeds.tolist(), ps=ps.tolist(), bias=bv.tolist(), layouts=list(lays),
                load=Wl.tolist(), whirl_ratio=wr)
    key = _key(params, axes)
    path = cache_dir(params) / f"bearing_table_{key}.npz"
    meta: dict[str, Any] = dict(speeds_rpm=speeds, pressures=ps, biases=bv, layouts=lays, load=Wl, whirl_ratio=wr, key=key)
    if use_cache and not refresh and path.is_file():
        with np.load(path) as z:
            data = {f: z[f] for f in FIELDS}
        return CoefficientTable(data=data, path=path, from_cache=True, **meta)
    shape = (len(ps), len(bv), len(lays), len(speeds))
    data = {f: np.full(shape + ((2, 2) if f in ("K", "D", "B") else (2, 4) if f == "B_injector" else ()),
                       np.nan) for f in FIELDS}
    data["ok"] = np.zeros(shape, bool)
    show = _progress_printer() if progress is True else (progress or None)
    n, i = int(np.prod(shape)), 0
    for ip, p in enumerate(ps):
        for ib, b in enumerate(bv):
            for il, lay in enumerate(lays):
                ov = {"injection.supply_pressure": float(p), "actuation.bias_voltage": float(b)}
                if lay != "config":
                    for name in INJECTORS:
                        ov[f"injection.injectors.{name}.open"] = name in LAYOUTS[lay]
                gb = GasBearing(params.with_overrides(ov))
                e0 = (0.0, 0.0)
                for js, rpm in enumerate(speeds):
                    om = rpm_to_rad(rpm)
                    try:
                        q = gb.equilibrium(Wl[0], Wl[1], om, e0=e0)
                        c = gb.coefficients(q.eX, q.eY, om, whirl_ratio=wr, static=q.static)
                        e0 = (q.eX, q.eY)
                        idx = (ip, ib, il, js)
                        data["eX"][idx], data["eY"][idx] = q.eX, q.eY
                        data["FX"][idx], data["FY"][idx] = c.static.force
                        data["flow"][idx] = c.static.injected_total
                        data["K"][idx], data["D"][idx], data["B"][idx] = c.K, c.D, c.B
                        data["B_injector"][idx] = c.B_injector
                        data["ok"][idx] = True
                    except (EquilibriumError, ValueError, RuntimeError):
                        pass              # no equilibrium (e.g. self-acting at rest): NaN, ok = False
                    i += 1
                    if show:
                        show(i, n, f"{rpm:7.0f} rpm {p / 1e5:4.1f} bar {b:4.1f} V {lay}")
    if use_cache:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.stem + f".tmp{os.getpid()}.npz")
        np.savez_compressed(tmp, **data)
        os.replace(tmp, path)
        path.with_suffix(".json").write_text(json.dumps({"axes": axes, "params": params.to_dict(),
                                                         "version": TABLE_VERSION}, indent=1, default=repr))
    return CoefficientTable(data=data, path=path if use_cache else None, from_cache=False, **meta)
