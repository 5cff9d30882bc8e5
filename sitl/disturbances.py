"""Disturbances D1 [m/s², world] and D2 [rad/s², body] of eqs (3) and (5).

Each model maps time t [s] to a 6-tuple (d_x, d_y, d_z, d_φ, d_θ, d_ψ) — D1 then D2 — or None
when it is identically zero (the hot path then skips it). Channels are named
``x, y, z, roll, pitch, yaw``. Random models draw from their own seeded generator, so a run is
reproducible for a seed.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

CHANNELS = ("x", "y", "z", "roll", "pitch", "yaw")
Sample = tuple[float, float, float, float, float, float]


def channel_mask(names: tuple[str, ...]) -> tuple[float, ...]:
    """Channel names → 0/1 mask over `CHANNELS`; raises ValueError naming a bad channel."""
    for n in names:
        if n not in CHANNELS:
            raise ValueError(f"unknown disturbance channel {n!r}; use {', '.join(CHANNELS)}")
    return tuple(1.0 if c in names else 0.0 for c in CHANNELS)


class Disturbance:
    """Base: no disturbance."""

    active = False
    """False only for the zero disturbance (the vehicle then skips sampling)."""

    def sample(self, t_s: float) -> Sample | None:
        return None


@dataclass(frozen=True)
class Constant(Disturbance):
    """A constant D1/D2 on the selected channels."""

    active = True

    values: Sample

    def sample(self, t_s: float) -> Sample | None:
        return self.values


@dataclass(frozen=True)
class Sinusoid(Disturbance):
    """d_i = amplitude · sin(ω t) on the selected channels. The paper's: 0.5 sin(2t) on all six."""

    active = True

    amplitude: float = 0.5
    omega_radps: float = 2.0
    mask: tuple[float, ...] = (1.0,) * 6

    def sample(self, t_s: float) -> Sample | None:
        s = self.amplitude * math.sin(self.omega_radps * t_s)
        m = self.mask
        return (s * m[0], s * m[1], s * m[2], s * m[3], s * m[4], s * m[5])


class Gusts(Disturbance):
    """Discrete (1 − cos) gusts at random times on the selected channels.

    Gusts start as a Poisson process of ``rate_hz``, each lasts ``duration_s`` and peaks at a
    uniformly drawn fraction of ``amplitude`` with a random sign per channel.
    """

    active = True

    def __init__(self, amplitude: float, mask: tuple[float, ...], seed: int,
                 rate_hz: float = 0.5, duration_s: float = 1.0) -> None:
        self._rng = random.Random(seed)
        self._amp, self._mask = amplitude, mask
        self._rate, self._dur = rate_hz, duration_s
        self._gusts: list[tuple[float, tuple[float, ...]]] = []
        self._next = self._rng.expovariate(rate_hz)

    def sample(self, t_s: float) -> Sample | None:
        while self._next <= t_s:
            peak = tuple(m * self._amp * self._rng.uniform(-1.0, 1.0) for m in self._mask)
            self._gusts.append((self._next, peak))
            self._next += self._rng.expovariate(self._rate)
        gusts, dur = self._gusts, self._dur
        # Gusts start in time order, so t_s − t0 falls along the list: the finished ones lead it.
        while gusts and not t_s - gusts[0][0] < dur:
            del gusts[0]
        o0 = o1 = o2 = o3 = o4 = o5 = 0.0
        for t0, (p0, p1, p2, p3, p4, p5) in gusts:
            w = 0.5 * (1.0 - math.cos(2.0 * math.pi * (t_s - t0) / dur))
            o0 += w * p0
            o1 += w * p1
            o2 += w * p2
            o3 += w * p3
            o4 += w * p4
            o5 += w * p5
        return (o0, o1, o2, o3, o4, o5)


class WhiteNoise(Disturbance):
    """Zero-mean Gaussian noise of standard deviation ``sigma`` per selected channel, per sample."""

    active = True

    def __init__(self, sigma: float, mask: tuple[float, ...], seed: int) -> None:
        self._rng = random.Random(seed)
        self._sigma, self._mask = sigma, mask

    def sample(self, t_s: float) -> Sample | None:
        g, s, m = self._rng.gauss, self._sigma, self._mask
        return tuple(g(0.0, s) * mi if mi else 0.0 for mi in m)  # type: ignore[return-value]


KINDS = ("none", "constant", "paper", "sin", "gust", "noise")


def make_disturbance(kind: str, amplitude: float | None = None, omega_radps: float = 2.0,
                     channels: tuple[str, ...] = CHANNELS, seed: int = 0) -> Disturbance:
    """Build a disturbance by name: none, constant, paper (= sin 0.5·sin(2t)), sin, gust, noise."""
    mask = channel_mask(channels)
    if kind == "none":
        return Disturbance()
    if kind == "constant":
        a = 0.0 if amplitude is None else amplitude
        return Constant(tuple(a * m for m in mask))  # type: ignore[arg-type]
    if kind in ("paper", "sin"):
        return Sinusoid(0.5 if amplitude is None else amplitude, omega_radps, mask)
    if kind == "gust":
        return Gusts(0.5 if amplitude is None else amplitude, mask, seed)
    if kind == "noise":
        return WhiteNoise(0.1 if amplitude is None else amplitude, mask, seed)
    raise ValueError(f"unknown disturbance {kind!r}; use {', '.join(KINDS)}")
