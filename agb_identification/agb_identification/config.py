"""``identification.yaml`` read once, every value checked against its range.

:class:`IdentificationConfig` is what the identifier node and ``agb identify``
use; :class:`SampleLimits` holds the physical range of one stream sample
(``record.max_*``): a sample outside it is a sensor or transport fault and is
treated as missing, never fitted. A bad value raises ``ParamError`` naming the
file and the key (one line, exit status 2 in the CLI and the nodes).

Ranges (what makes a value meaningful, not what today's values happen to be):

* ``sample_time`` > 0 and below ``0.45 / band[0]``: the peak picking of the
  initial guess looks for the first modes below 0.45 of the sampling rate;
* ``window``, ``reference`` > 0; ``settle``, ``rest`` >= 0 [s]; ``window`` at
  most ``node.buffer`` (the node cannot fit more than it keeps);
* ``pre_samples`` an integer >= 0 and shorter than the window;
* ``onset_threshold`` in (0, 1) (a fraction of the peak force);
* ``speed_tolerance``, ``amplitude_fraction`` in (0, 1];
* ``hammer.peak`` in (0, max_force], ``hammer.duration`` at least one sample
  and shorter than the window;
* ``fit.tolerance`` in (0, 1), ``max_iterations`` in [1, 10000],
  ``band`` 0 < low < high;
* ``node.buffer`` in (window, 600] s (600 s = 3 million samples at 5 kHz,
  about 100 MB of buffered Python floats);
* ``max_displacement``, ``max_force``, ``max_speed``, ``gap`` > 0.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from agb_common.params import ParamError, Params, load

__all__ = ["SampleLimits", "IdentificationConfig"]


@dataclass(frozen=True)
class SampleLimits:
    """Largest physical |displacement| [m], |force| [N] and |speed| [rad/s] of a
    stream sample (``record.max_*`` of identification.yaml)."""
    displacement: float
    force: float
    speed: float

    @classmethod
    def from_params(cls, p: Params | None = None) -> SampleLimits:
        r = (p if p is not None else load("identification")).section("record")
        return cls(r.float("max_displacement", positive=True), r.float("max_force", positive=True),
                   r.float("max_speed", positive=True))

    def ok(self, x: float, y: float, kind: str) -> bool:
        """One sample (two floats) of ``kind`` "displacement" | "force" | "speed"
        (speed: x = omega, y = angle) is finite and inside its range."""
        if kind == "speed":
            # the encoder angle only has to be finite and not absurd (wrapped or
            # unwrapped, the pipeline unwraps it)
            return abs(x) <= self.speed and abs(y) <= 1e12
        lim = self.displacement if kind == "displacement" else self.force
        return abs(x) <= lim and abs(y) <= lim          # False for nan, too

    def mask(self, y: np.ndarray, angle: np.ndarray, omega: np.ndarray, force: np.ndarray) -> np.ndarray:
        """Per sample: all values finite and inside the ranges (arrays (N, 2),
        (N,), (N,), (N, 2))."""
        with np.errstate(invalid="ignore"):
            return ((np.abs(y) <= self.displacement).all(axis=1) & (np.abs(force) <= self.force).all(axis=1)
                    & (np.abs(omega) <= self.speed) & (np.abs(angle) <= 1e12))

    def describe(self) -> str:
        return (f"|displacement| <= {self.displacement:g} m, |force| <= {self.force:g} N, "
                f"|speed| <= {self.speed:g} rad/s")


@dataclass(frozen=True)
class IdentificationConfig:
    dt: float                 # [s] sample time
    gap: float                # [m] bearing gap for the amplitude check
    window: float             # [s] fitted length after each impact
    pre: int                  # [samples] before the onset
    onset_threshold: float
    speed_tolerance: float
    amplitude_fraction: float
    reference: float          # [s]
    settle: float             # [s]
    rest: float               # [s]
    peak: float               # [N] hammer
    duration: float           # [s] hammer
    tol: float
    max_iter: int
    symmetric_mass: bool
    band: tuple[float, float]
    buffer: float             # [s] kept by the node
    limits: SampleLimits

    @classmethod
    def from_params(cls, p: Params | None = None, *, dt: float | None = None,
                    gap: float | None = None) -> IdentificationConfig:
        """From identification.yaml; ``dt`` / ``gap`` are the defaults for
        ``record.sample_time`` / ``record.gap`` when those are null (the plant's
        step and the bearing clearance)."""
        p = p if p is not None else load("identification")
        h, r, f, nd = p.section("hammer"), p.section("record"), p.section("fit"), p.section("node")
        band = f.floats("band", 2, positive=True)
        if not band[0] < band[1]:
            raise ParamError(p.source, "fit.band", f"must be [low, high] with low < high, got {band}")
        if r.get_any("sample_time", None) is not None:
            dt = r.float("sample_time", positive=True, hi=0.45 / band[0])
        elif dt is None:
            dt = load("agb_plant_sim:plant").float("step.dt", positive=True)
        if not (np.isfinite(dt) and 0 < dt <= 0.45 / band[0]):
            raise ParamError(p.source, "record.sample_time",
                             f"the plant's step {dt} s is outside (0, 0.45 / band[0] = {0.45 / band[0]:g}] s")
        if r.get_any("gap", None) is not None:
            gap = r.float("gap", positive=True)
        elif gap is None:
            gap = load("agb_plant_sim:bearing").float("bearing.clearance", positive=True)
        buffer = nd.float("buffer", positive=True, hi=600.0)
        window = r.float("window", positive=True, hi=buffer)
        pre = r.int("pre_samples", lo=0, hi=max(int(window / dt) - 1, 0))
        limits = SampleLimits.from_params(p)
        duration = h.float("duration", lo=dt, hi=window)
        return cls(
            dt=float(dt), gap=float(gap), window=window, pre=pre,
            onset_threshold=_open_unit(r, "onset_threshold"),
            speed_tolerance=r.float("speed_tolerance", positive=True, hi=1.0),
            amplitude_fraction=r.float("amplitude_fraction", positive=True, hi=1.0),
            reference=r.float("reference", positive=True, hi=buffer),
            settle=r.float("settle", nonnegative=True, hi=buffer),
            rest=r.float("rest", nonnegative=True, hi=buffer),
            peak=h.float("peak", positive=True, hi=limits.force), duration=duration,
            tol=_open_unit(f, "tolerance"), max_iter=f.int("max_iterations", lo=1, hi=10000),
            symmetric_mass=f.bool("symmetric_mass"), band=(band[0], band[1]), buffer=buffer, limits=limits)

    def stream_options(self) -> dict[str, Any]:
        """Keyword arguments of :func:`agb_identification.pipeline.identify_stream`
        (besides the window)."""
        return dict(gap=self.gap, pre=self.pre, onset_threshold=self.onset_threshold,
                    speed_tolerance=self.speed_tolerance, amplitude_fraction=self.amplitude_fraction,
                    tol=self.tol, max_iter=self.max_iter, symmetric_mass=self.symmetric_mass,
                    band=self.band, limits=self.limits)


def _open_unit(p: Params, key: str) -> float:
    v = p.float(key, positive=True, hi=1.0)
    if v == 1.0:
        raise ParamError(p.source, f"{p.prefix}{key}", f"must lie in (0, 1), got {v}")
    return v
