"""Analysis of recorded run-ups: speed-resolved amplitudes from a bag.

Disc displacement (X, Y) [m], speed [rad/s] and encoder angle [rad] are
joined on their ``step`` index. Over consecutive windows of ``revs`` whole
revolutions (by the encoder angle) :func:`synchronous_amplitude` gives the 1X
(once-per-revolution) amplitude and phase of each axis, by projecting on
exp(-i angle), and :func:`envelope` the peak radial displacement;
:func:`waterfall` gives Hann-windowed spectra over fixed-length segments
(thesis Figs. 4.7-4.8).

Two implementations of the same definitions:

* the array functions (:func:`runup_arrays`, :func:`envelope`, ...) hold the
  whole record (for tests and short records);
* :class:`RunupAccumulator` takes the record in blocks of any size and keeps
  O(1) state: per-window running sums for the envelope and 1X, one segment
  for the waterfall, the open window's samples up to ``orbit_cap`` (8,192)
  for the orbits and for the 1X, which then uses the array functions'
  formulas and gives their numbers to the last bit (a longer window, below
  ~150 rpm, falls back to running sums: equal to rounding).
  :func:`analyze_runup` streams a bag through it, so memory does not grow
  with the run's length (only the result curves do: about 60 bytes per
  4-revolution window and ~2 kB per 0.1 s waterfall line).

The phase is that of the 1X component relative to the encoder's zero
(``angle`` = 0): x(t) ~ A cos(angle + phase).
"""
from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agb_common.results import ResultMapping
from agb_tools.bag import BagError, BagReader, fields, read_bag

__all__ = ["runup_arrays", "synchronous_amplitude", "envelope", "amplitude_at", "waterfall",
           "RunupAccumulator", "RunupAnalysis", "analyze_runup", "runup_topics",
           "RunupRecord", "Envelope", "SyncAmplitude", "Waterfall"]

TWO_PI = 2 * math.pi
DISPLACEMENT = "agb_msgs/msg/DiscDisplacement"
SPEED = "agb_msgs/msg/RotorSpeed"


# -- typed results (read-only mappings over their fields, agb_common.results) ------------

@dataclass(frozen=True, eq=False)
class RunupRecord(ResultMapping):
    """A run-up joined on ``step``: disc ``x``, ``y`` [m], ``omega`` [rad/s], encoder ``angle`` [rad]."""
    step: np.ndarray
    x: np.ndarray
    y: np.ndarray
    omega: np.ndarray
    angle: np.ndarray


@dataclass(frozen=True, eq=False)
class Envelope(ResultMapping):
    """Peak radial displacement ``peak`` [m] per window at its mean speed ``rpm``."""
    rpm: np.ndarray
    peak: np.ndarray


@dataclass(frozen=True, eq=False)
class SyncAmplitude(ResultMapping):
    """1X amplitude [m] and phase [rad] of X and Y per window at its mean speed ``rpm``."""
    rpm: np.ndarray
    x_amp: np.ndarray
    y_amp: np.ndarray
    x_phase: np.ndarray
    y_phase: np.ndarray


@dataclass(frozen=True, eq=False)
class Waterfall(ResultMapping):
    """Spectra ``amp`` (n, m) [m] of n segments at speeds ``rpm`` (n,), frequencies ``freq_hz`` (m,)."""
    rpm: np.ndarray
    freq_hz: np.ndarray
    amp: np.ndarray


# -- whole-record reference implementation -------------------------------------------------

def runup_arrays(bag: str | Path, namespace: str = "/agb") -> RunupRecord:
    recs = read_bag(bag, [f"{namespace}/displacement", f"{namespace}/speed"])
    d = fields(recs[f"{namespace}/displacement"], "step", "x", "y")
    s = fields(recs[f"{namespace}/speed"], "step", "omega", "angle")
    # align on the step index (both are published every step)
    common, i_d, i_s = np.intersect1d(d["step"], s["step"], return_indices=True)
    return RunupRecord(step=common, x=d["x"][i_d], y=d["y"][i_d], omega=s["omega"][i_s], angle=s["angle"][i_s])


def _windows(angle: np.ndarray, revs: int) -> list[slice]:
    """Slices covering ``revs`` whole revolutions each (by the encoder angle)."""
    turns = np.cumsum(np.r_[0.0, np.mod(np.diff(angle), 2 * math.pi)]) / (2 * math.pi)
    edges = np.searchsorted(turns, np.arange(0.0, turns[-1], revs))
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:]) if b - a >= 8]


def synchronous_amplitude(a: Mapping[str, np.ndarray], revs: int = 4) -> SyncAmplitude:
    """1X amplitude [m] and phase [rad] of X and Y per window of ``revs`` revolutions."""
    out: dict[str, list[float]] = {k: [] for k in ("rpm", "x_amp", "y_amp", "x_phase", "y_phase")}
    for sl in _windows(a["angle"], revs):
        e = np.exp(-1j * a["angle"][sl])
        for ax in ("x", "y"):
            sig = a[ax][sl] - a[ax][sl].mean()
            c = 2 * np.mean(sig * e)
            out[f"{ax}_amp"].append(abs(c))
            out[f"{ax}_phase"].append(np.angle(c))
        out["rpm"].append(np.mean(a["omega"][sl]) * 60 / (2 * math.pi))
    return SyncAmplitude(**{k: np.array(v) for k, v in out.items()})


def envelope(a: Mapping[str, np.ndarray], revs: int = 4) -> Envelope:
    """Peak radial displacement sqrt(x²+y²) [m] per window of ``revs`` revolutions."""
    r = np.hypot(a["x"], a["y"])
    rpm, peak = [], []
    for sl in _windows(a["angle"], revs):
        rpm.append(np.mean(a["omega"][sl]) * 60 / (2 * math.pi))
        peak.append(r[sl].max())
    return Envelope(rpm=np.array(rpm), peak=np.array(peak))


def amplitude_at(curve_rpm: np.ndarray, curve_val: np.ndarray, rpm: float) -> float:
    """Value of a speed-resolved curve at ``rpm`` (linear interpolation)."""
    order = np.argsort(curve_rpm)
    return float(np.interp(rpm, curve_rpm[order], curve_val[order]))


def _spectra(segs: np.ndarray, dt: float, fmax: float):
    n = segs.shape[1]
    w = np.hanning(n)
    nfft = 4 * n
    f = np.fft.rfftfreq(nfft, dt)
    keep = f <= fmax
    segs = segs - segs.mean(axis=1, keepdims=True)
    amp = 2 * np.abs(np.fft.rfft(segs * w, nfft, axis=1)) / w.sum()
    return f[keep], amp[:, keep]


def waterfall(a: Mapping[str, np.ndarray], dt: float, window: float = 0.05, fmax: float = 600.0,
              axis: str = "x") -> Waterfall:
    """Spectra of one axis over consecutive windows of ``window`` seconds
    (Hann-windowed, amplitude-corrected, zero-padded to 4x): the waterfall of
    thesis Figs. 4.7-4.8. Returns ``rpm`` (n,), ``freq_hz`` (m,) and ``amp``
    (n, m) in metres."""
    n = max(16, int(round(window / dt)))
    sig = a[axis]
    nwin = len(sig) // n
    if nwin < 1:
        raise ValueError(f"record of {len(sig)} samples is shorter than one {window} s window")
    f, amp = _spectra(sig[:nwin * n].reshape(nwin, n), dt, fmax)
    rpm = a["omega"][:nwin * n].reshape(nwin, n).mean(axis=1) * 60 / (2 * math.pi)
    return Waterfall(rpm=rpm, freq_hz=f, amp=amp)


# -- streaming implementation ----------------------------------------------------------------

class RunupAccumulator:
    """The envelope, 1X and waterfall of a record fed in blocks (see module doc).

    ``revs``: revolutions per envelope/1X window; ``dt`` [s], ``wf_window``
    [s], ``fmax`` [Hz], ``axis``: the waterfall's. Orbits: ``orbit_revs``
    revolutions from the first crossing of each speed in ``orbit_rpm``, and
    the window with the largest peak; at most ``orbit_cap`` samples each."""

    def __init__(self, dt: float, revs: int = 4, wf_window: float = 0.1, fmax: float = 600.0,
                 axis: str = "x", orbit_rpm=(), orbit_revs: float = 2.0, orbit_cap: int = 8192):
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"sample time must be positive, got {dt}")
        if axis not in ("x", "y"):
            raise ValueError(f"axis must be x or y, got {axis!r}")
        self.dt, self.revs, self.fmax, self.axis = dt, int(revs), fmax, axis
        self.n = 0
        self.max_radius = 0.0
        self.gaps = 0
        self.last_step: int | None = None
        self._acc = 0.0                 # cumulative encoder angle [rad], summed as np.cumsum does
        self._last_angle: float | None = None
        self.curves: dict[str, list[float]] = {k: [] for k in ("rpm", "peak", "x_amp", "y_amp", "x_phase", "y_phase")}
        self._win: int | None = None               # index of the open window and its running sums
        self._open_window(None)
        self.n_seg = max(16, int(round(wf_window / dt)))
        self._seg, self._seg_w, self._fill = np.empty(self.n_seg), np.empty(self.n_seg), 0
        self.wf_rpm: list[float] = []
        self.wf_amp: list[np.ndarray] = []
        self.wf_freq: np.ndarray | None = None
        self.orbit_targets = sorted(float(r) for r in orbit_rpm)
        self.orbit_revs, self.orbit_cap = float(orbit_revs), int(orbit_cap)
        self.orbits: list[dict] = []
        self.peak_orbit: dict[str, Any] | None = None
        self._capture: dict[str, Any] | None = None
        self._crossed: set[float] = set()
        self._prev_rpm: float | None = None

    # -- feeding --------------------------------------------------------------------
    def add(self, step, x, y, omega, angle) -> None:
        """A block of joined samples (arrays of equal length, in step order)."""
        step = np.asarray(step, np.int64)
        x, y = np.asarray(x, float), np.asarray(y, float)
        omega, angle = np.asarray(omega, float), np.asarray(angle, float)
        if step.size == 0:
            return
        prev = step[0] - 1 if self.last_step is None else self.last_step
        breaks = np.flatnonzero(np.diff(np.r_[prev, step]) > 1)     # sample i follows a gap
        self.gaps += breaks.size
        self.last_step = int(step[-1])
        # cumulative angle, exactly as np.cumsum(np.r_[0, mod(diff(angle))]) over the record
        if self._last_angle is None:
            cum = np.cumsum(np.r_[0.0, np.mod(np.diff(angle), TWO_PI)])
        else:
            cum = np.cumsum(np.r_[self._acc, np.mod(np.diff(np.r_[self._last_angle, angle]), TWO_PI)])[1:]
        self._acc, self._last_angle = float(cum[-1]), float(angle[-1])
        turns = cum / TWO_PI
        # window i holds the samples with i*revs <= turns < (i+1)*revs (the reference's searchsorted)
        rv = float(self.revs)
        win = np.floor(turns / rv).astype(np.int64)
        win -= turns < win * rv
        win += turns >= (win + 1) * rv
        r = np.hypot(x, y)
        self.max_radius = max(self.max_radius, float(r.max()))
        self.n += step.size
        cuts = np.flatnonzero(np.diff(win)) + 1
        for a, b in zip(np.r_[0, cuts], np.r_[cuts, step.size]):
            self._window(int(win[a]), x[a:b], y[a:b], omega[a:b], angle[a:b], r[a:b])
        self._waterfall(x if self.axis == "x" else y, omega, breaks)
        self._orbits(x, y, omega, turns)

    def _open_window(self, w) -> None:
        self._win, self._n, self._so, self._peak = w, 0, 0.0, -1.0
        self._sx = self._sy = 0.0
        self._se = self._sxe = self._sye = 0j
        self._cur: list[tuple[np.ndarray, ...]] = []
        self._cur_n = 0

    def _window(self, w, x, y, omega, angle, r) -> None:
        if w != self._win:
            self._close_window()
            self._open_window(w)
        e = np.exp(-1j * angle)
        self._n += x.size
        self._so += float(omega.sum())
        self._peak = max(self._peak, float(r.max()))
        self._sx += float(x.sum())
        self._sy += float(y.sum())
        self._se += complex(e.sum())
        self._sxe += complex((x * e).sum())
        self._sye += complex((y * e).sum())
        k = min(x.size, self.orbit_cap - self._cur_n)
        if k > 0:
            self._cur.append((x[:k], y[:k], omega[:k], angle[:k]))
        self._cur_n += x.size

    def _close_window(self) -> None:
        if self._win is None or self._n < 8:
            return
        n, c = self._n, self.curves
        c["peak"].append(self._peak)
        if n <= self.orbit_cap:
            # the window is held: the reference's own formulas, same numbers to the last bit
            x, y, w, a = (np.concatenate([p[i] for p in self._cur]) for i in range(4))
            rpm = np.mean(w) * 60 / (2 * math.pi)
            e = np.exp(-1j * a)
            for ax, v in (("x", x), ("y", y)):
                z = 2 * np.mean((v - v.mean()) * e)
                c[f"{ax}_amp"].append(abs(z))
                c[f"{ax}_phase"].append(np.angle(z))
        else:
            # a long window (slow rotor): running sums, equal to rounding;
            # 2 mean((x - mean x) e) = 2 (mean(x e) - mean(x) mean(e))
            rpm = self._so / n * 60 / TWO_PI
            for ax, s, se in (("x", self._sx, self._sxe), ("y", self._sy, self._sye)):
                zs = 2 * (se / n - (s / n) * (self._se / n))
                c[f"{ax}_amp"].append(abs(zs))
                c[f"{ax}_phase"].append(math.atan2(zs.imag, zs.real))
        c["rpm"].append(rpm)
        if self.peak_orbit is None or self._peak > self.peak_orbit["peak"]:
            self.peak_orbit = {"rpm": rpm, "peak": self._peak, "label": f"largest peak, {rpm:.0f} rpm",
                               "x": np.concatenate([p[0] for p in self._cur]),
                               "y": np.concatenate([p[1] for p in self._cur])}

    def _waterfall(self, sig, omega, breaks) -> None:
        """Fill fixed-length segments; a lost sample restarts the segment."""
        n, i, size = self.n_seg, 0, sig.size
        bset = [int(b) for b in breaks if b > 0]
        if breaks.size and breaks[0] == 0:
            self._fill = 0
        while i < size:
            j = min(size, i + n - self._fill)
            nxt = next((b for b in bset if i < b < j), None)
            if nxt is not None:
                j = nxt
            m = j - i
            self._seg[self._fill:self._fill + m] = sig[i:j]
            self._seg_w[self._fill:self._fill + m] = omega[i:j]
            self._fill += m
            if self._fill == n:
                f, amp = _spectra(self._seg[None, :], self.dt, self.fmax)
                self.wf_freq = f
                self.wf_amp.append(amp[0])
                self.wf_rpm.append(self._seg_w.mean() * 60 / TWO_PI)
                self._fill = 0
            elif nxt is not None:
                self._fill = 0
            i = j

    def _orbits(self, x, y, omega, turns) -> None:
        rpm = omega * 60 / TWO_PI
        seq = np.r_[rpm[0] if self._prev_rpm is None else self._prev_rpm, rpm]
        self._prev_rpm = float(rpm[-1])
        first = {}
        for tgt in self.orbit_targets:              # first crossing of each target in this block
            if tgt in self._crossed:
                first[tgt] = 0                      # crossed while another orbit was captured
                continue
            sgn = np.sign(seq - tgt)
            hit = np.flatnonzero((sgn[:-1] != sgn[1:]) | (sgn[1:] == 0))
            if hit.size:
                first[tgt] = int(hit[0])
        self._crossed.update(first)
        i = 0
        while i < x.size:
            if self._capture is None:
                pending = [(k, t) for t, k in first.items() if t in self.orbit_targets]
                if not pending:
                    return
                k, tgt = min(pending)
                self.orbit_targets.remove(tgt)
                i = max(i, k)
                self._capture = {"target": tgt, "t0": turns[i], "parts": [], "n": 0, "start": rpm[i]}
            cap = self._capture
            end = i + int(np.searchsorted(turns[i:], cap["t0"] + self.orbit_revs))
            end = min(end, i + self.orbit_cap - cap["n"])
            cap["parts"].append((x[i:end], y[i:end], omega[i:end]))
            cap["n"] += end - i
            if end < x.size or cap["n"] >= self.orbit_cap:
                w = np.concatenate([p[2] for p in cap["parts"]])
                self.orbits.append({"rpm": float(w.mean()) * 60 / TWO_PI, "label": f"{cap['target']:.0f} rpm",
                                    "start_rpm": float(cap["start"]),
                                    "x": np.concatenate([p[0] for p in cap["parts"]]),
                                    "y": np.concatenate([p[1] for p in cap["parts"]])})
                self._capture = None
            i = end

    # -- results ----------------------------------------------------------------------
    def finish(self) -> dict:
        """The curves; the open window and segment are dropped, as the array functions do."""
        c = {k: np.array(v) for k, v in self.curves.items()}
        wf = None
        if self.wf_amp:
            assert self.wf_freq is not None                 # set with the first spectrum
            wf = Waterfall(rpm=np.array(self.wf_rpm), freq_hz=self.wf_freq, amp=np.array(self.wf_amp))
        orbits = self.orbits + ([self.peak_orbit] if self.peak_orbit is not None else [])
        return {"envelope": Envelope(rpm=c["rpm"], peak=c["peak"]),
                "sync": SyncAmplitude(**{k: c[k] for k in ("rpm", "x_amp", "y_amp", "x_phase", "y_phase")}),
                "waterfall": wf, "orbits": orbits}


@dataclass
class RunupAnalysis:
    """What :func:`analyze_runup` found in a bag (curves as the array functions give them)."""
    bag: Path
    namespace: str
    dt: float
    samples: int
    first_step: int | None
    last_step: int | None
    join_gaps: int                     # breaks in the step sequence of the joined record
    unmatched: int                     # steps with a displacement or a speed sample only
    max_radius: float                  # [m] over every sample
    envelope: Envelope
    sync: SyncAmplitude
    waterfall: Waterfall | None
    orbits: list = field(default_factory=list)
    waterfall_window: float = 0.1

    def summary(self, rpm_1x: float = 7000.0) -> dict:
        """The numbers `agb runup` and `agb analyze` print (peak, 1X at ``rpm_1x``, ...)."""
        env, sync = self.envelope, self.sync
        out = {"bag": str(self.bag), "namespace": self.namespace, "samples": self.samples,
               "first_step": self.first_step, "last_step": self.last_step, "dt_s": self.dt,
               "join_gaps": self.join_gaps, "unmatched_samples": self.unmatched,
               "max_radius_m": self.max_radius, "windows": int(env["rpm"].size),
               "peak_radial_m": None, "peak_rpm": None, "sync_1x_at_7000rpm_m": None,
               "waterfall_1x_energy_share": None}
        if env["rpm"].size:
            i = int(env["peak"].argmax())
            r = np.hypot(sync["x_amp"], sync["y_amp"])
            j = int(r.argmax())
            out.update(peak_radial_m=float(env["peak"][i]), peak_rpm=float(env["rpm"][i]),
                       rpm_range=[float(env["rpm"].min()), float(env["rpm"].max())],
                       sync_1x_peak_m=float(r[j]), sync_1x_peak_rpm=float(sync["rpm"][j]))
            if sync["rpm"].min() <= rpm_1x <= sync["rpm"].max():
                out[f"sync_1x_at_{rpm_1x:.0f}rpm_m"] = amplitude_at(sync["rpm"], r, rpm_1x)
        if self.waterfall is not None:
            wf = self.waterfall
            # share of the spectral energy within the Hann main lobe (+-2/T) of 1X
            near1x = np.abs(wf["freq_hz"][None, :] - wf["rpm"][:, None] / 60) <= 2 / self.waterfall_window
            out["waterfall_1x_energy_share"] = float((wf["amp"] ** 2 * near1x).sum() / (wf["amp"] ** 2).sum())
        return out


def runup_topics(reader: BagReader, namespace: str | None = None) -> tuple[str, str, str]:
    """(namespace, displacement topic, speed topic) of a run-up bag."""
    disp = {t.rsplit("/", 1)[0]: t for t, ty in reader.topics.items() if ty == DISPLACEMENT}
    speed = {t.rsplit("/", 1)[0]: t for t, ty in reader.topics.items() if ty == SPEED}
    common = sorted(set(disp) & set(speed))
    if namespace is not None:
        ns = namespace.rstrip("/")
        if ns not in common:
            raise BagError(f"{reader.path}: no {DISPLACEMENT} and {SPEED} topics in namespace "
                           f"{namespace!r} (namespaces with both: {common or 'none'})")
        return ns, disp[ns], speed[ns]
    if len(common) != 1:
        raise BagError(f"{reader.path}: " + (
            f"several namespaces with displacement and speed: {common}; choose one with --namespace"
            if common else f"needs a {DISPLACEMENT} and a {SPEED} topic in one namespace; "
                           f"has {sorted(reader.topics)}"))
    ns = common[0]
    return ns, disp[ns], speed[ns]


class _Join:
    """Displacement and speed samples joined on ``step``, emitted in blocks."""

    def __init__(self, block: int):
        self.block = block
        self.pend: tuple[dict[int, tuple[float, float]], ...] = ({}, {})   # step -> (x, y) / (omega, angle)
        self.cols: list[list[float]] = [[] for _ in range(5)]
        self.unmatched = 0

    def put(self, which: int, k: int, a: float, b: float) -> bool:
        other = self.pend[1 - which].pop(k, None)
        if other is None:
            self.pend[which][k] = (a, b)
            if len(self.pend[which]) > 2 * self.block:           # the other topic lost samples
                lo = min(self.pend[which])
                del self.pend[which][lo]
                self.unmatched += 1
            return False
        d, s = ((a, b), other) if which == 0 else (other, (a, b))
        c = self.cols
        c[0].append(k); c[1].append(d[0]); c[2].append(d[1]); c[3].append(s[0]); c[4].append(s[1])
        return len(c[0]) >= self.block

    def take(self):
        out = [np.array(c) for c in self.cols]
        self.cols = [[] for _ in range(5)]
        return out


def analyze_runup(bag: str | Path, namespace: str | None = None, revs: int = 4, dt: float | None = None,
                  wf_window: float = 0.1, fmax: float = 600.0, axis: str = "x",
                  orbit_rpm=(2000.0, 4000.0, 6000.0, 8000.0, 10000.0), block: int = 4096,
                  progress=None, reader: BagReader | None = None) -> RunupAnalysis:
    """Stream a run-up bag through :class:`RunupAccumulator` (bounded memory,
    see the module doc). ``dt`` [s] defaults to the step period of the
    displacement header stamps; ``progress(fraction)`` is called per block.
    ``reader``: the bag already open (left open), e.g. for another pass over it."""
    bag = Path(bag)
    with contextlib.nullcontext(reader) if reader is not None else BagReader(bag) as r:
        ns, t_d, t_s = runup_topics(r, namespace)
        total = r.counts[t_d] + r.counts[t_s]
        if not r.counts[t_d] or not r.counts[t_s]:
            raise BagError(f"{bag}: {t_d} has {r.counts[t_d]} and {t_s} {r.counts[t_s]} messages")
        des = r.deserialize
        # the loop types' bytes read with loop_codec when the bag defines them as it does
        fast_d, fast_s = r.raw_decoder(t_d), r.raw_decoder(t_s)
        join, acc, first, last, seen = _Join(block), None, None, None, 0

        def feed():
            nonlocal acc
            cols = join.take()
            if not cols[0].size:
                return
            if acc is None:
                step_dt = dt
                if step_dt is None and last is not None and last[0] > first[0]:
                    step_dt = round((last[1] - first[1]) / (last[0] - first[0])) / 1e9   # to the ns
                if not step_dt:
                    raise BagError(f"{bag}: cannot tell the sample time (one step, or equal "
                                   "header stamps); give it (--dt)")
                acc = RunupAccumulator(step_dt, revs=revs, wf_window=wf_window, fmax=fmax, axis=axis,
                                       orbit_rpm=orbit_rpm)
            acc.add(*cols)

        for topic, _, raw in r.messages([t_d, t_s]):
            seen += 1
            if topic == t_d:
                if fast_d is not None and raw[1] == 1:
                    sec, nsec, _, k, x, y = fast_d(raw)[:6]
                else:
                    m = des(raw, DISPLACEMENT)
                    k, x, y, sec, nsec = int(m.step), m.x, m.y, m.header.stamp.sec, m.header.stamp.nanosec
                last = (k, sec * 1_000_000_000 + nsec)
                if first is None:
                    first = last
                full = join.put(0, k, x, y)
            else:
                if fast_s is not None and raw[1] == 1:
                    k, w, a = fast_s(raw)[3:6]
                else:
                    m = des(raw, SPEED)
                    k, w, a = int(m.step), m.omega, m.angle
                full = join.put(1, k, w, a)
            if full:
                feed()
                if progress is not None:
                    progress(seen / total)
        feed()
    if acc is None:
        raise BagError(f"{bag}: no step has both a displacement and a speed sample")
    res = acc.finish()
    assert first is not None                                # acc exists: a displacement was read
    return RunupAnalysis(bag=bag, namespace=ns, dt=acc.dt, samples=acc.n, first_step=first[0],
                         last_step=acc.last_step, join_gaps=acc.gaps,
                         unmatched=join.unmatched + len(join.pend[0]) + len(join.pend[1]),
                         max_radius=acc.max_radius, envelope=res["envelope"], sync=res["sync"],
                         waterfall=res["waterfall"], orbits=res["orbits"], waterfall_window=wf_window)
