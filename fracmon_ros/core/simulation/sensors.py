"""Simulated sensors: a uniformly sampled signal read out at a real sensor's jittered instants.

A real force/torque sensor or encoder publishes at a nominal rate ``R`` with timing jitter and
the odd lost message.  :class:`SensorSampler` turns a signal known on a fine uniform grid into such
a stream: message ``k`` is taken at

    s_k = (k + φ)/R + u_k · j/R,   u_k ~ U(−1, 1),                                         (1)

(``φ`` a phase offset in periods, ``j`` the jitter as a fraction of the period, ``j < 1/2`` so
the stamps stay in order), its value is the signal **linearly interpolated** at ``s_k`` on the
grid, and it is dropped with probability ``p`` (independently).  Linear interpolation is exact for
the force of a first-order-hold simulation (the force *is* piecewise linear between its samples)
and has error ≤ ``h² max|y''|/8`` for a response on a grid of spacing ``h`` — simulate the
response on a grid a few times finer than the sensor period (the exact discretisation gives the
same values at the coarse grid points for a piecewise-linear force, so nothing else changes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.networks.network import Network
from fracmon_ros.core.simulation.simulator import NetworkSimulator

__all__ = ["SensorSampler", "SensorPair", "SensorReadout", "SensorMessages"]

FloatArray = npt.NDArray[np.float64]


class SensorSampler:
    """Stamps and values of one simulated sensor, block by block (module docstring, eq. 1).

    Parameters
    ----------
    rate
        Nominal message rate ``R`` (Hz).
    jitter
        ``j``, fraction of the period (0 ≤ j < 0.5).
    drop
        Probability ``p`` a message is lost, in [0, 1).
    phase
        ``φ``, offset of the first stamp, in periods.
    seed
        Seed of the jitter and drops.

    Raises
    ------
    ConfigurationError
        A setting out of range.
    """

    def __init__(self, rate: float, jitter: float = 0.0, drop: float = 0.0, phase: float = 0.0,
                 seed: int = 0) -> None:
        if not (math.isfinite(rate) and rate > 0):
            raise ConfigurationError(f"sensor rate must be finite and positive, got {rate!r}")
        if not 0.0 <= jitter < 0.5:
            raise ConfigurationError(f"sensor jitter must be in [0, 0.5) of the period, got "
                                     f"{jitter!r}")
        if not 0.0 <= drop < 1.0:
            raise ConfigurationError(f"sensor drop probability must be in [0, 1), got {drop!r}")
        self.rate = float(rate)
        self.jitter = float(jitter)
        self.drop = float(drop)
        self.phase = float(phase)
        self._rng = np.random.default_rng(seed)
        self._next = None  # index k of the next message
        self._prev: tuple[float, float] | None = None  # last grid point of the previous block
        self.dropped = 0

    def reset(self) -> None:
        """Forget the stream position (a restarted sample clock)."""
        self._next = None
        self._prev = None

    def sample(self, start_time: float, grid_period: float, values: npt.ArrayLike
               ) -> tuple[FloatArray, FloatArray]:
        """The messages of one block of grid samples.

        The block's grid samples ``values`` are at ``start_time + i·grid_period``; its messages
        are those whose instant (1) lies before the block's last grid time and after the
        previous ones (blocks must be consecutive).

        Parameters
        ----------
        start_time
            Time of the first grid sample (s).
        grid_period
            Grid spacing ``h`` (s), > 0.
        values
            The signal on the grid (non-empty, 1-D).

        Returns
        -------
        tuple of ndarray
            ``(stamps, values)``, the values linearly interpolated at the stamps.

        Raises
        ------
        InputDataError
            ``values`` empty or not 1-D.
        ConfigurationError
            ``grid_period`` not finite and positive.
        """
        v = np.asarray(values, dtype=float)
        if v.ndim != 1 or v.size == 0:
            raise InputDataError(f"values must be a non-empty 1-D array, got shape {v.shape}")
        h = float(grid_period)
        if not (math.isfinite(h) and h > 0):
            raise ConfigurationError(f"grid_period must be finite and positive, got "
                                     f"{grid_period!r}")
        t = start_time + h * np.arange(v.size)
        if self._prev is not None and self._prev[0] < t[0]:
            t = np.concatenate(([self._prev[0]], t))
            v = np.concatenate(([self._prev[1]], v))
        self._prev = (float(t[-1]), float(v[-1]))
        period = 1.0 / self.rate
        if self._next is None:
            self._next = math.ceil(t[0] * self.rate - self.phase + self.jitter)
        # the last message whose instant cannot exceed the grid: k ≤ (t_end·R − φ − j)
        last = math.floor(t[-1] * self.rate - self.phase - self.jitter)
        if last < self._next:
            return np.zeros(0), np.zeros(0)
        k = np.arange(self._next, last + 1)
        self._next = last + 1
        stamps = (k + self.phase) * period
        if self.jitter:
            stamps = stamps + self._rng.uniform(-self.jitter, self.jitter, k.size) * period
        keep = self._rng.random(k.size) >= self.drop
        self.dropped += int(k.size - keep.sum())
        stamps = stamps[keep]
        return stamps, np.interp(stamps, t, v)


@dataclass(frozen=True, eq=False)
class SensorMessages:
    """One block's sensor messages.

    Attributes
    ----------
    force_stamps, force
        Stamps (s) and values of the force messages.
    displacement_stamps, displacement
        Stamps (s) and values of the displacement messages.
    """

    force_stamps: FloatArray
    force: FloatArray
    displacement_stamps: FloatArray
    displacement: FloatArray


class SensorPair:
    """A force sensor and a displacement sensor reading two signals on one grid.

    The displacement sensor's instants are at phase ½ of the force sensor's, each with its own
    jitter and drops.  For signals known only on the grid the readout error is the grid's
    linear-interpolation error, ``h² max|y''|/8`` (grid spacing ``h``).

    Parameters
    ----------
    rate, jitter, drop
        As :class:`SensorSampler`, for both.
    seed
        The two sensors' seeds are spawned from it.
    """

    def __init__(self, rate: float, jitter: float = 0.0, drop: float = 0.0,
                 seed: int = 0) -> None:
        seeds = np.random.SeedSequence(seed).spawn(2)
        self.force = SensorSampler(rate, jitter, drop, 0.0, seeds[0])
        self.displacement = SensorSampler(rate, jitter, drop, 0.5, seeds[1])

    @property
    def dropped(self) -> int:
        """Messages both sensors lost so far."""
        return self.force.dropped + self.displacement.dropped

    def reset(self) -> None:
        """Restart both sensors' streams (the next block starts a new one)."""
        self.force.reset()
        self.displacement.reset()

    def read(self, start_time: float, grid_period: float, force: npt.ArrayLike,
             displacement: npt.ArrayLike) -> SensorMessages:
        """The messages of one block of grid samples (see :meth:`SensorSampler.sample`).

        Parameters
        ----------
        start_time, grid_period
            As :meth:`SensorSampler.sample`.
        force, displacement
            The two signals on the grid.

        Returns
        -------
        SensorMessages

        Raises
        ------
        InputDataError, ConfigurationError
            As :meth:`SensorSampler.sample`.
        """
        fs, fv = self.force.sample(start_time, grid_period, force)
        xs, xv = self.displacement.sample(start_time, grid_period, displacement)
        return SensorMessages(fs, fv, xs, xv)


class SensorReadout:
    """A network driven by force blocks and read out by a :class:`SensorPair`.

    The force samples (period ``dt``, first-order hold) are interpolated linearly onto a grid
    ``oversample`` times finer and the network is simulated exactly on it — the same values at the
    coarse samples as a simulation at ``dt`` — so the sensors read the response between the
    samples to ``h² max|x''|/8`` on the fine grid.

    Parameters
    ----------
    network
        The network.
    dt
        Force sample period (s).
    rate, jitter, drop, seed
        The sensors (:class:`SensorPair`).
    oversample
        Fine-grid factor; None: the smallest integer giving a fine grid of at most a quarter of
        the sensor period.

    Raises
    ------
    ConfigurationError
        ``oversample`` not a positive integer, or a setting the simulator or sensors refuse.
    """

    def __init__(self, network: Network, dt: float, rate: float, jitter: float = 0.0,
                 drop: float = 0.0, seed: int = 0, oversample: int | None = None) -> None:
        if oversample is None:
            oversample = max(1, math.ceil(4.0 * rate * dt - 1e-9))
        if int(oversample) != oversample or oversample < 1:
            raise ConfigurationError(f"oversample must be a positive integer, got "
                                     f"{oversample!r}")
        self.dt = float(dt)
        self.oversample = int(oversample)
        self.simulator = NetworkSimulator(network, self.dt / self.oversample, hold="foh")
        self.sensors = SensorPair(rate, jitter, drop, seed)
        self._last: tuple[float, float] | None = None  # time and value of the last force sample

    def restart(self) -> None:
        """A restarted sample clock: the sensors' streams restart (the state carries on)."""
        self.sensors.reset()
        self._last = None

    def step_block(self, start_time: float, force: npt.ArrayLike,
                   displacement_noise=None) -> SensorMessages:
        """The messages of one force block whose first sample is at ``start_time`` (s).

        Parameters
        ----------
        start_time
            Time of the block's first sample (s); a block that does not follow the previous one
            restarts the sensor streams.
        force
            The block's forces.
        displacement_noise
            Optional ``displacement_noise(x)``, adds measurement noise to the fine response.

        Returns
        -------
        SensorMessages
        """
        f = np.asarray(force, dtype=float)
        t = start_time + self.dt * np.arange(f.size)
        h = self.dt / self.oversample
        if self._last is not None and abs(self._last[0] + self.dt - start_time) < 1e-6 * self.dt:
            t_src = np.concatenate(([self._last[0]], t))
            f_src = np.concatenate(([self._last[1]], f))
            fine_t = self._last[0] + h * np.arange(1, self.oversample * f.size + 1)
        else:  # first block, or after a gap: the streams start again at this block
            if self._last is not None:
                self.sensors.reset()
            t_src, f_src = t, f
            fine_t = start_time + h * np.arange(self.oversample * (f.size - 1) + 1)
        fine_f = np.interp(fine_t, t_src, f_src)
        fine_x = self.simulator.step_block(fine_f)
        if displacement_noise is not None:
            fine_x = displacement_noise(fine_x)
        self._last = (float(t[-1]), float(f[-1]))
        return self.sensors.read(float(fine_t[0]), h, fine_f, fine_x)
