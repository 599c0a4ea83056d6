"""The communication channel between the master's and the slave's computers: one packet each
way per sample, delayed, jittered and lost by a seeded model, deterministic for a seed.

Timing (stated, not from a source): the packet a side sends at sample j (t_j = j T) leaves with
a one-way delay ``d_j = delay + v_j + u_j`` [s], where ``v_j`` is the time-varying part, a
first-order Gauss-Markov process of standard deviation ``delay_variation`` and correlation time
``delay_correlation`` (exact AR(1) discretisation, ``v_j = a v_{j-1} + sqrt(1 - a^2) sigma n_j``
with ``a = exp(-T / tau)``, stationary from j = 0), and ``u_j`` the jitter, uniform on
``[0, jitter]`` and independent per packet; ``d_j`` is clipped at 0. The receiver reads it at
the first of its samples at or after the arrival, and no earlier than the sample after it was
sent: ``k_j = j + max(1, ceil(d_j / T))``. So the shortest one-way latency is one sample (a
round trip of 2 T with ``delay: 0``).

Loss: each packet is lost independently with probability ``loss``, or (``loss_model:
bursty``) by the Gilbert model (the Gilbert-Elliott chain with no loss in the good state and
every packet lost in the bad one): P(good -> bad) = p, P(bad -> good) = r = 1/burst_length, so
that the mean burst is ``burst_length`` packets and the stationary loss rate
p / (p + r) = ``loss``; the chain starts in its stationary distribution.

What the receiver does (as a UDP teleoperator does): each sample it uses the newest packet
(highest sequence number) that has arrived; a packet overtaken by a newer one is discarded, and
when nothing new arrives (loss, or a longer delay) it holds the last packet it used. Before the
first packet arrives it has none (the method's initial values).

Measured timing: ``timing_trace`` names a live link's trace (hapticsim serve's timing.csv, the
shipped scenarios/timing/*.csv); its per-sample ages (how many samples old the command the
device held was) are added to every packet's delay, both ways, from ``timing_trace_start`` on.

Everything is drawn at reset from ``numpy.random.default_rng`` seeded with (``seed``, direction),
the two directions independent; :func:`schedule` gives, per receiving sample, the index of the
packet in use, so a channel is tested on hand-made sequences without a run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import StrictStr

from ...settings import TIME_MAX, F, Int, Time, key, section

FORWARD, BACKWARD = 0, 1
"""The directions: master -> slave, slave -> master (the second seed of each stream)."""


@section
class ChannelSettings:
    """The channel between master and slave, the same model each way, independently seeded per
    direction (hapticsim.sampled.teleop.channel): a packet a sample, delay, jitter, loss; the
    receiver holds the newest packet that has arrived."""

    delay: F = key(
        0.05,
        "s",
        "one-way delay each way (the round trip is twice it); at least one sample is always added "
        "by the sampling itself",
        ge=0,
        le=10,
    )
    delay_variation: F = key(
        0.0,
        "s",
        "standard deviation of the time-varying part of the delay (a seeded first-order "
        "Gauss-Markov process)",
        ge=0,
        le=10,
    )
    delay_correlation: F = key(
        0.1, "s", "correlation time of the delay's variation", gt=0, le=TIME_MAX
    )
    jitter: F = key(
        0.0, "s", "extra delay per packet, uniform on [0, jitter], independent", ge=0, le=10
    )
    loss: F = key(0.0, "-", "packet loss rate (fraction of packets lost)", ge=0, le=0.99)
    loss_model: Literal["independent", "bursty"] = key(
        "independent", "-", "independent losses, or bursty (the Gilbert model)"
    )
    burst_length: F = key(
        4.0, "packets", "mean length of a burst of losses (loss_model: bursty)", ge=1, le=1e6
    )
    seed: Int = key(0, "-", "of the channel's random streams", ge=0, le=2**63 - 1)
    timing_trace: StrictStr | None = key(
        None,
        "-",
        "a live link's timing trace (scenarios/timing/*.csv) whose per-sample ages [samples] are "
        "added to every packet's delay, both ways; absolute or relative to the scenario file",
        max_length=4096,
    )
    timing_trace_start: Time = key(0.0, "s", "where in the timing trace the replay starts")


def delays(
    c: Any, T: float, K: int, direction: int, ages: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(one-way delay of each packet [s] (K,), lost (K,) bool) for packets 0..K-1 sent at
    t_j = j T in ``direction``; ``ages``: a timing trace's per-sample ages [samples] (K,),
    added as ``ages[j] T`` (the caller reads the trace: this side reads no files)."""
    rng = np.random.default_rng([int(c.seed), direction])
    n = rng.standard_normal(K)
    u = rng.random(K)
    w = rng.random(K)
    v = np.zeros(K)
    if c.delay_variation > 0.0:
        a = math.exp(-T / c.delay_correlation)
        v[0] = c.delay_variation * n[0]
        s = math.sqrt(1.0 - a * a) * c.delay_variation
        for j in range(1, K):
            v[j] = a * v[j - 1] + s * n[j]
    d = np.maximum(c.delay + v + c.jitter * u, 0.0)
    if ages is not None:
        d = d + np.asarray(ages, dtype=float) * T
    return d, lost(c, w)


def lost(c: Any, w: np.ndarray) -> np.ndarray:
    """Which packets are lost, from uniform draws ``w`` (one a packet)."""
    if c.loss == 0.0:
        return np.zeros(len(w), dtype=bool)
    if c.loss_model == "independent":
        return w < c.loss
    r = 1.0 / c.burst_length
    p = c.loss * r / (1.0 - c.loss)
    if p > 1.0:
        raise ValueError(
            f"channel.burst_length: {c.burst_length:g} packets is too short for a loss rate of "
            f"{c.loss:g} (need burst_length >= 1 / (1 - loss) = {1 / (1 - c.loss):.4g})"
        )
    out = np.empty(len(w), dtype=bool)
    bad = bool(w[0] < c.loss)  # the stationary distribution
    out[0] = bad
    for j in range(1, len(w)):
        bad = (w[j] >= r) if bad else (w[j] < p)
        out[j] = bad
    return out


def delay_samples(d: Any, T: float) -> Any:
    """Samples a packet of one-way delay ``d`` [s] takes: ``max(1, ceil(d / T))`` (the module
    docstring's timing), elementwise for an array; ceil with a guard against d = n T computed as
    n T (1 + 1e-16)."""
    return np.maximum(1, np.ceil(np.asarray(d) / T - 1e-9).astype(np.int64))


def schedule(d: np.ndarray, lost: np.ndarray, T: float) -> np.ndarray:
    """For each receiving sample k = 0..K-1, the index of the newest packet arrived by then
    (-1: none yet), from each packet's delay ``d`` [s] and ``lost`` flag (the module docstring's
    timing; overtaken packets are discarded, the last one held)."""
    K = len(d)
    j = np.arange(K)
    arrive = j + delay_samples(d, T)
    ok = ~lost & (arrive < K)
    best = np.full(K, -1, dtype=np.int64)
    np.maximum.at(best, arrive[ok], j[ok])
    return np.maximum.accumulate(best)


@dataclass
class Link:
    """One direction: the sender ``send``s one packet a sample; the receiver ``receive``s, at
    sample k, the newest packet arrived (None before the first). ``latest`` is the
    :func:`schedule`; ``age(k)`` is how old the packet in use is [samples] (-1: none)."""

    latest: np.ndarray

    def __post_init__(self) -> None:
        self._sent: list = []
        self._latest = self.latest.tolist()  # ints: read once a sample

    def send(self, packet: Any) -> None:
        self._sent.append(packet)

    def receive(self, k: int) -> Any:
        j = self._latest[k]
        return None if j < 0 else self._sent[j]

    def age(self, k: int) -> int:
        j = self._latest[k]
        return -1 if j < 0 else k - j


@dataclass
class Channel:
    """Both directions for a run of K samples at period T [s] (deterministic for the seed)."""

    forward: Link
    backward: Link

    @classmethod
    def of(cls, c: Any, T: float, K: int, ages: np.ndarray | None = None) -> Channel:
        """``ages``: the timing trace's ages [samples], if ``c.timing_trace`` names one."""
        links = [Link(schedule(*delays(c, T, K, d, ages), T)) for d in (FORWARD, BACKWARD)]
        return cls(*links)
