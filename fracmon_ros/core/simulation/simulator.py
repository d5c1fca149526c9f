"""Time-domain simulation of spring/damper networks by exact discretisation, block by block.

The network's state-space model ``ż = A z + B f``, ``y = C z + D f``
(:func:`~fracmon_ros.core.simulation.state_space.network_state_space`, massless nodes included) is
discretised exactly for the chosen hold (:mod:`~fracmon_ros.core.simulation.state_space`, eq. (5)):

    z[n+1] = Φ z[n] + Γ₀ f[n] + Γ₁ f[n+1],    y[n] = C z[n] + D f[n].                      (1)

**State and streaming.**  ``z[n]`` is the state at sample time ``t_n = nΔt``.  As in
``scipy.signal.lsim`` the initial state is ``z[0]`` at the first sample and the force is held
(ZOH) or interpolated (FOH) from there on; the default is rest, ``z[0] = 0``.  With the triangle
hold ``z[n]`` depends on ``f[n]``, so a stream carries the state at its **last processed sample**
with that sample's force, and a block starts from the strictly causal

    ξ[k] = z[k] − Γ₁ f[k] = Φ z[k−1] + Γ₀ f[k−1],   ξ[n+1] = Φ ξ[n] + Γ f[n],
    y[n] = C ξ[n] + D′ f[n],   Γ = ΦΓ₁ + Γ₀,   D′ = D + CΓ₁                                  (2)

(``ξ[0] = z[0] − Γ₁ f[0]`` for the first block).  For ``hold="zoh"`` ``Γ₁ = 0`` and ``ξ = z``.

**Block solver.**  In modal coordinates ``η = V⁻¹ξ`` (``a_i = e^{λ_i Δt}``, ``g = V⁻¹Γ``,
``c = C V``) a block of ``N`` samples is cut into chunks of ``L`` samples starting at ``n₀``:

    y[n₀+m] = Σ_i c_i a_i^m η_i[n₀]  +  Σ_{j=0}^{m} h[m−j] f[n₀+j],                          (3)
    h[0] = D′,   h[k] = Σ_i c_i a_i^{k−1} g_i,
    η[n₀+L] = a^L ⊙ η[n₀] + Σ_{j=0}^{L−1} a^{L−1−j} ⊙ g f[n₀+j].

The free responses of all chunks are one matrix product with the table ``c_i a_i^m``, the forced
responses one batched FFT convolution with ``h`` (exact linear convolution, length ``2L``), the
chunk-start states one matrix product plus a recursion over chunks — O(N·(modes + log L)) work
in a few BLAS calls instead of a per-sample loop.  Without a well-conditioned modal basis the
same scheme runs with dense powers ``C Φ^m`` and ``Φ^m Γ``.  Splitting a signal into blocks of any
sizes changes the result only by rounding.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.fft as sfft

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.networks.network import Network
from fracmon_ros.core.simulation.state_space import (
    DiscreteStateSpace,
    DiscretizationMethod,
    Drive,
    Hold,
    StateSpace,
    check_dt,
    check_hold,
    expm_discretization,
    modal_gains,
    network_state_space,
    select_modal_form,
)

__all__ = ["NetworkSimulator", "simulate", "BlockPropagator"]

FloatArray = npt.NDArray[np.float64]

_TABLE_ENTRIES = 1 << 18
"""Budget (entries) for the free-response table ``L × n_out × n_modes``, which sets the chunk
length ``L``: the table must stay in cache (a table that spills out of it slows the block
solver down more than the shorter chunks cost)."""
_GROUP_ENTRIES = 1 << 21
"""Budget (entries) for the per-group output temporaries of the block solver."""
_MAX_CHUNK = 2048
_MIN_CHUNK = 32


def _check_force(force: npt.ArrayLike, name: str = "force") -> FloatArray:
    f = np.asarray(force, dtype=float)
    if f.ndim != 1:
        raise InputDataError(f"{name} must be a 1-D array of samples, got shape {f.shape}")
    bad = np.flatnonzero(~np.isfinite(f))
    if bad.size:
        raise InputDataError(f"{name}[{bad[0]}] = {f[bad[0]]}: {name} samples must be finite "
                             f"({bad.size} non-finite)")
    return f


def _chunk_length(n_out: int, n_modes: int) -> int:
    budget = _TABLE_ENTRIES // max(1, n_out * max(1, n_modes))
    length = 1 << max(0, int(np.floor(np.log2(max(1, budget)))))
    return int(min(_MAX_CHUNK, max(_MIN_CHUNK, length)))


@dataclass
class _Tables:
    """Precomputed per-chunk tables of (3) for chunk length ``L``."""

    free: np.ndarray  # (L·n_out, r): row m·n_out + o = c_o a^m   (dense: C Φ^m)
    drive: np.ndarray  # (L, r): row j = a^{L−1−j} g              (dense: Φ^{L−1−j} Γ)
    impulse: FloatArray  # (L, n_out): h[k]


class BlockPropagator:
    """Recursion (2) of one discretised model, evaluated block-wise by (3).

    Works in modal coordinates when :func:`~fracmon_ros.core.simulation.state_space.modal_form` is
    well conditioned (``method`` "auto"/"modal"), else with the dense ``Φ`` of the matrix
    exponential.  ``coords`` ↔ state: ``ξ = V η`` (modal) or ``ξ = η`` (dense).

    Parameters
    ----------
    ss
        The continuous model.
    dt
        Sample period (s).
    hold
        ``"foh"`` or ``"zoh"``.
    method
        As :func:`~fracmon_ros.core.simulation.state_space.discretize`.
    chunk
        Chunk length ``L`` of the block solver (samples); None: chosen from the model size.

    Raises
    ------
    ConfigurationError
        A bad ``dt``, ``hold``, ``method`` or ``chunk``.
    NumericalError
        ``method="modal"`` with ill-conditioned eigenvectors.
    """

    def __init__(self, ss: StateSpace, dt: float, hold: Hold = "foh",
                 method: DiscretizationMethod = "auto", chunk: int | None = None) -> None:
        self.ss = ss
        self.dt = check_dt(dt)
        self.hold = check_hold(hold)
        n = ss.n_states
        n_out = ss.C.shape[0]
        self.n_out = n_out
        modal = select_modal_form(ss, method) if n else None
        self.modal = modal is not None or n == 0
        if n == 0:
            self._V = np.zeros((0, 0))
            self._Vinv = np.zeros((0, 0))
            self._a = np.zeros(0)
            self._g = np.zeros(0)
            self._g0 = np.zeros(0)
            self._g1 = np.zeros(0)
            self._c = np.zeros((n_out, 0))
            self._dprime = ss.D[:, 0].copy()
        elif modal is not None:
            b = modal.Vinv @ ss.B[:, 0]
            a, g0, g1 = modal_gains(modal, b, self.dt, self.hold)
            self._V, self._Vinv = modal.V, modal.Vinv
            self._lam_dt = modal.eigenvalues * self.dt
            self._a = a
            self._g = a * g1 + g0
            self._g0, self._g1 = g0, g1
            self._c = ss.C @ modal.V
            self._dprime = ss.D[:, 0] + np.real(self._c @ g1)
        else:
            Phi, G0, G1 = expm_discretization(ss.A, ss.B, self.dt, self.hold)
            self._Phi = Phi
            self._g = Phi @ G1[:, 0] + G0[:, 0]
            self._g0, self._g1 = G0[:, 0].copy(), G1[:, 0].copy()
            self._c = ss.C
            self._dprime = ss.D[:, 0] + ss.C @ G1[:, 0]
            self._powers: dict[int, FloatArray] = {}
        self.n_coords = n
        self.dtype = np.result_type(self._c, self._g)
        self.chunk = int(chunk) if chunk is not None else _chunk_length(n_out, n)
        if self.chunk < 1:
            raise ConfigurationError(f"chunk = {chunk} must be a positive number of samples")
        self._tables = self._build_tables(self.chunk)
        self._hfft: dict[int, tuple[int, np.ndarray]] = {}

    # --- coordinates -----------------------------------------------------------------------
    def to_coords(self, state: np.ndarray) -> np.ndarray:
        """Modal (or dense) coordinates of the carried state ``ξ``.

        Parameters
        ----------
        state
            ``ξ``.

        Returns
        -------
        ndarray
        """
        return self._Vinv @ state if self.modal else np.array(state, dtype=float)

    def to_state(self, coords: np.ndarray) -> FloatArray:
        """Carried state ``ξ`` (real) from coordinates.

        Parameters
        ----------
        coords
            The coordinates.

        Returns
        -------
        ndarray
        """
        return np.real(self._V @ coords) if self.modal else np.array(coords, dtype=float)

    def start_from_initial(self, coords: np.ndarray, f0: float) -> np.ndarray:
        """``ξ[k] = z[k] − Γ₁ f[k]`` from the coordinates of ``z[k]`` and the force ``f[k]``.

        Parameters
        ----------
        coords
            Coordinates of ``z[k]``.
        f0
            ``f[k]``.

        Returns
        -------
        ndarray
            Coordinates of ``ξ[k]``.
        """
        return coords - self._g1 * f0

    def start_from_last(self, coords: np.ndarray, f_last: float) -> np.ndarray:
        """``ξ[k] = Φ z[k−1] + Γ₀ f[k−1]`` from the last sample's state and force.

        Parameters
        ----------
        coords
            Coordinates of ``z[k−1]``.
        f_last
            ``f[k−1]``.

        Returns
        -------
        ndarray
            Coordinates of ``ξ[k]``.
        """
        return self._power_coords(coords, 1) + self._g0 * f_last

    def state_at_sample(self, xi: np.ndarray, f: float) -> np.ndarray:
        """Coordinates of ``z[k] = ξ[k] + Γ₁ f[k]``.

        Parameters
        ----------
        xi
            Coordinates of ``ξ[k]``.
        f
            ``f[k]``.

        Returns
        -------
        ndarray
        """
        return xi + self._g1 * f

    def discrete(self) -> DiscreteStateSpace:
        """The model (1) as dense matrices (for inspection and reference loops).

        Returns
        -------
        DiscreteStateSpace
        """
        n = self.n_coords
        if self.modal:
            Phi = np.real((self._V * self._a) @ self._Vinv) if n else np.zeros((0, 0))
            G0 = np.real(self._V @ self._g0) if n else np.zeros(0)
            G1 = np.real(self._V @ self._g1) if n else np.zeros(0)
        else:
            Phi, G0, G1 = self._Phi, self._g0, self._g1
        return DiscreteStateSpace(Phi, G0[:, None], G1[:, None], self.ss.C, self.ss.D, self.dt,
                                  self.hold, "modal" if self.modal else "expm")

    def spectral_radius(self) -> float:
        """``max |eig Φ|``: 1 at most for the exact discretisation of a passive network.

        In the modal form the eigenvalues of ``Φ = V diag(a) V⁻¹`` are the ``a = e^{λΔt}``
        themselves, so no n × n matrix is formed; the dense form asks LAPACK.

        Returns
        -------
        float
            0 for a model without states; NaN if ``Φ`` is not finite.
        """
        if self.n_coords == 0:
            return 0.0
        if self.modal:
            a = self._a
        else:
            if not np.all(np.isfinite(self._Phi)):
                return float("nan")
            a = np.linalg.eigvals(self._Phi)
        return float(np.max(np.abs(a))) if np.all(np.isfinite(a)) else float("nan")

    # --- tables ----------------------------------------------------------------------------
    def _power_coords(self, coords: np.ndarray, m: int) -> np.ndarray:
        """``a^m ⊙ η`` (modal) or ``Φ^m ξ`` (dense)."""
        if self.modal:
            return np.exp(self._lam_dt * m) * coords if self.n_coords else coords
        if m not in self._powers:
            if len(self._powers) > 8:
                self._powers.clear()
            self._powers[m] = np.linalg.matrix_power(self._Phi, m)
        return self._powers[m] @ coords

    def _build_tables(self, L: int) -> _Tables:
        n, n_out = self.n_coords, self.n_out
        if n == 0:
            free = np.zeros((L * n_out, 0))
            drive = np.zeros((L, 0))
        elif self.modal:
            powers = np.exp(np.arange(L)[:, None] * self._lam_dt[None, :])  # a^m, (L, r)
            free = (powers[:, None, :] * self._c[None, :, :]).reshape(L * n_out, n)
            drive = powers[::-1] * self._g[None, :]
        else:
            free = np.empty((L, n_out, n))
            drive = np.empty((L, n))
            row = self._c.copy()
            col = self._g.copy()
            for m in range(L):
                free[m] = row
                drive[L - 1 - m] = col
                row = row @ self._Phi
                col = self._Phi @ col
            free = free.reshape(L * n_out, n)
        impulse = np.empty((L, n_out))
        impulse[0] = self._dprime
        if L > 1:
            impulse[1:] = np.real(free[: (L - 1) * n_out].reshape(L - 1, n_out, n) @ self._g
                                  ) if n else 0.0
        return _Tables(free=free, drive=drive, impulse=impulse)

    def _impulse_fft(self, length: int) -> tuple[int, np.ndarray]:
        if length not in self._hfft:
            if len(self._hfft) >= 16:  # blocks of many different lengths: keep the cache small
                self._hfft.clear()
            nfft = sfft.next_fast_len(2 * length - 1, real=True)
            self._hfft[length] = (nfft, sfft.rfft(self._tables.impulse[:length], nfft, axis=0))
        return self._hfft[length]

    # --- the block solver --------------------------------------------------------------------
    def run(self, coords: np.ndarray, force: FloatArray) -> tuple[FloatArray, np.ndarray]:
        """Outputs ``y`` of (2)–(3) for ``force`` from coordinates ``coords``.

        Parameters
        ----------
        coords
            Coordinates of ``ξ`` at the first sample.
        force
            The block's forces (``N`` samples).

        Returns
        -------
        tuple
            ``(y, coords_last)``: ``y`` (N × n_out) and the coordinates of ``ξ[N−1]``, at the last
            sample.
        """
        N = force.size
        n, n_out, L = self.n_coords, self.n_out, self.chunk
        if N == 0:
            return np.zeros((0, n_out)), coords
        n_c = -(-N // L)
        Lc = L if n_c > 1 else N
        U = np.zeros(n_c * Lc)
        U[:N] = force
        U = U.reshape(n_c, Lc)
        tab = self._tables

        # Chunk-start coordinates: η_{c+1} = a^Lc η_c + Σ_j a^{Lc−1−j} g f_c[j].
        drive = tab.drive[L - Lc :]
        starts = np.empty((n_c, n), dtype=np.result_type(self.dtype, coords))
        starts[0] = coords
        if n_c > 1:
            S = U[:-1] @ drive
            if self.modal:
                a_chunk = np.exp(self._lam_dt * Lc) if n else np.zeros(0)
                for c in range(n_c - 1):
                    starts[c + 1] = a_chunk * starts[c] + S[c]
            else:
                for c in range(n_c - 1):
                    starts[c + 1] = self._power_coords(starts[c], Lc) + S[c]
        m = N - (n_c - 1) * Lc - 1  # the last sample is m samples into the last chunk
        final = self._power_coords(starts[-1], m) + U[-1, :m] @ tab.drive[L - m :]

        # Outputs, in groups of chunks so that temporaries stay within the budget.
        nfft, Hf = self._impulse_fft(Lc)
        free = tab.free[: Lc * n_out]
        y = np.empty((n_c, Lc, n_out))
        group = max(1, _GROUP_ENTRIES // (Lc * n_out))
        for c0 in range(0, n_c, group):
            c1 = min(n_c, c0 + group)
            Uf = sfft.rfft(U[c0:c1], nfft, axis=1)
            if n_out == 1:
                forced = sfft.irfft(Uf * Hf[:, 0], nfft, axis=1)[:, :Lc, None]
            else:
                forced = sfft.irfft(Uf[:, :, None] * Hf[None], nfft, axis=1)[:, :Lc]
            y[c0:c1] = forced
            if n:
                y[c0:c1] += np.real(starts[c0:c1] @ free.T).reshape(c1 - c0, Lc, n_out)
        return y.reshape(n_c * Lc, n_out)[:N], final


class NetworkSimulator:
    """Streaming exact simulation of a network: force blocks in, displacement blocks out.

    :attr:`state` is the state vector (coordinates: :attr:`state_space` ``.state_names``) at the
    most recent processed sample, time ``time − dt``, whose force is :attr:`last_force`; before the
    first sample of a run it is the initial state at :attr:`time` and ``last_force`` is None.
    Copying both to another simulator continues the run exactly.

    Parameters
    ----------
    network
        The network.
    dt
        Sample period (s).
    hold
        ``"foh"`` (force linear between samples, default — no half-sample delay against
        ``G(jω)``) or ``"zoh"`` (force constant over each sample period).
    outputs
        None for the input node's displacement (``step_block`` returns shape ``(N,)``), or
        ``"all"`` / a sequence of node indices (shape ``(N, n_outputs)``).
    initial_state
        The state at the first sample (default: rest).
    method
        See :func:`~fracmon_ros.core.simulation.state_space.discretize`.
    chunk
        Overrides the block solver's chunk length.
    drive
        ``"force"`` (blocks are forces at the input node) or ``"acceleration"`` (blocks are the
        input node's prescribed acceleration,
        :func:`~fracmon_ros.core.simulation.state_space.network_state_space`).

    Raises
    ------
    ConfigurationError
        A bad setting, or a network that has no state-space model.
    NumericalError
        ``method="modal"`` with ill-conditioned eigenvectors, or a singular condensation.
    """

    def __init__(self, network: Network, dt: float, hold: Hold = "foh",
                 outputs: Sequence[int] | str | None = None,
                 initial_state: npt.ArrayLike | None = None,
                 method: DiscretizationMethod = "auto", chunk: int | None = None,
                 drive: Drive = "force") -> None:
        self._dt = check_dt(dt)
        self._hold = check_hold(hold)
        self._outputs = outputs
        self._drive: Drive = drive
        self._method: DiscretizationMethod = method
        self._chunk = chunk
        self._network = network
        self._prop = self._propagator(network)
        self._pending: tuple[Network, BlockPropagator] | None = None
        self._coords = self._prop.to_coords(np.zeros(self._prop.n_coords))
        self._last_force: float | None = None
        self._index = 0
        if initial_state is not None:
            self.state = initial_state

    @property
    def _settings(self) -> tuple:
        """What besides the network determines the propagator."""
        return (self._dt, self._hold, self._outputs, self._drive, self._method, self._chunk)

    def _propagator(self, network: Network) -> BlockPropagator:
        ss = network_state_space(network, self._outputs, self._drive)
        return BlockPropagator(ss, self._dt, self._hold, self._method, self._chunk)

    # --- properties --------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Sample period (s)."""
        return self._dt

    @property
    def hold(self) -> str:
        """``"foh"`` or ``"zoh"``."""
        return self._hold

    @property
    def network(self) -> Network:
        """The network simulated from :attr:`time` on (a pending :meth:`set_network` included)."""
        return self._pending[0] if self._pending else self._network

    @property
    def state_space(self) -> StateSpace:
        """Continuous model of the network :attr:`state` belongs to (before a pending swap)."""
        return self._prop.ss

    @property
    def discrete(self) -> DiscreteStateSpace:
        """The exact discrete model (1) of that network."""
        return self._prop.discrete()

    @property
    def spectral_radius(self) -> float:
        """``max |eig Φ|`` of that discrete model (:meth:`BlockPropagator.spectral_radius`)."""
        return self._prop.spectral_radius()

    @property
    def output_nodes(self) -> tuple[int, ...]:
        """Node of each output column."""
        return self._prop.ss.output_nodes

    @property
    def sample_index(self) -> int:
        """Number of force samples processed since the last reset (index of the next sample)."""
        return self._index

    @property
    def time(self) -> float:
        """Time (s) of the next sample: ``sample_index · dt``."""
        return self._index * self._dt

    @property
    def state(self) -> FloatArray:
        """State at the last processed sample (or the initial state), see the class docstring."""
        return self._prop.to_state(self._coords)

    @state.setter
    def state(self, value: npt.ArrayLike) -> None:
        z = self._prop.ss._check_state(value, "state")
        self._coords = self._prop.to_coords(z)

    @property
    def last_force(self) -> float | None:
        """Force of the last processed sample; None before the first sample of a run."""
        return self._last_force

    @last_force.setter
    def last_force(self, value: float | None) -> None:
        if value is not None:
            value = float(value)
            if not np.isfinite(value):
                raise InputDataError(f"last_force = {value} must be finite (or None)")
        self._last_force = value

    # --- operations --------------------------------------------------------------------------
    def reset(self, initial_state: npt.ArrayLike | None = None) -> None:
        """Back to sample 0 at ``initial_state``; a pending network is applied.

        Parameters
        ----------
        initial_state
            The state at sample 0 (default rest).
        """
        if self._pending:
            self._network, self._prop = self._pending
            self._pending = None
        self._index = 0
        self._last_force = None
        self._coords = self._prop.to_coords(np.zeros(self._prop.n_coords))
        if initial_state is not None:
            self.state = initial_state

    def set_network(self, network: Network | NetworkSimulator) -> None:
        """Swap in ``network`` (e.g. a damaged copy) from the next sample on, at :attr:`time`.

        The physical state is kept: at the first sample of the next block the node displacements and
        velocities of the old network (with that sample's force) become the new network's state
        (:meth:`StateSpace.state_from_nodes`).

        Parameters
        ----------
        network
            The new network, with the same nodes and input node; or a simulator of it, whose
            discretisation is taken instead of computed again if its settings (``dt``, hold,
            outputs, drive, method, chunk) are these (for a 1000-node ladder that is most of a
            second: a caller that has built one to check the network passes it here).

        Raises
        ------
        ConfigurationError
            Another node count or input node, or a network that has no state-space model.
        """
        prepared = None
        if isinstance(network, NetworkSimulator):
            if network._settings == self._settings and not network._pending:
                prepared = network._prop
            network = network.network
        old = self._network
        if network.n_nodes != old.n_nodes:
            raise ConfigurationError(
                f"network: {network.name} has {network.n_nodes} nodes, the simulated "
                f"{old.name} has {old.n_nodes}; set_network keeps the node set")
        if network.input_node != old.input_node:
            raise ConfigurationError(f"network: input node {network.input_node} differs from "
                                     f"{old.input_node}")
        self._pending = (network, prepared or self._propagator(network))

    def _state_now(self, f0: float) -> np.ndarray:
        """Coordinates of the state at :attr:`time`, whose force sample is ``f0``."""
        if self._last_force is None:
            return self._coords
        xi = self._prop.start_from_last(self._coords, self._last_force)
        return self._prop.state_at_sample(xi, f0)

    def _apply_pending(self, f0: float) -> None:
        assert self._pending is not None
        new_net, new_prop = self._pending
        old_ss, new_ss = self._prop.ss, new_prop.ss
        z_old = self._prop.to_state(self._state_now(f0))
        z_new = new_ss.state_from_nodes(old_ss.node_displacements(z_old, f0),
                                        old_ss.node_velocities(z_old, f0))
        self._network, self._prop, self._pending = new_net, new_prop, None
        self._coords = new_prop.to_coords(z_new)
        self._last_force = None  # z_new is the state at the next sample itself

    def step_block(self, force: npt.ArrayLike) -> FloatArray:
        """Displacement at each sample of ``force`` (N), continuing from the carried state.

        Parameters
        ----------
        force
            The block's input samples.

        Returns
        -------
        ndarray
            ``(N,)`` for the input node, else ``(N, n_outputs)``.

        Raises
        ------
        InputDataError
            ``force`` not 1-D or non-finite.
        """
        f = _check_force(force)
        if f.size == 0:
            return np.zeros((0,) if self._outputs is None else (0, self._prop.n_out))
        if self._pending:
            self._apply_pending(float(f[0]))
        if self._last_force is None:
            xi0 = self._prop.start_from_initial(self._coords, float(f[0]))
        else:
            xi0 = self._prop.start_from_last(self._coords, self._last_force)
        y, xi_last = self._prop.run(xi0, f)
        self._coords = self._prop.state_at_sample(xi_last, float(f[-1]))
        self._last_force = float(f[-1])
        self._index += f.size
        return y[:, 0].copy() if self._outputs is None else y


def simulate(network: Network, force: npt.ArrayLike, dt: float, hold: Hold = "foh",
             outputs: Sequence[int] | str | None = None,
             initial_state: npt.ArrayLike | None = None,
             method: DiscretizationMethod = "auto", drive: Drive = "force") -> FloatArray:
    """Displacement response of ``network`` to the input samples ``force`` (one block).

    Parameters
    ----------
    network, dt, hold, outputs, method, drive
        As :class:`NetworkSimulator` (``drive="acceleration"``: ``force`` is the input node's
        prescribed acceleration).
    force
        The input samples.
    initial_state
        The state at the first sample (default rest).

    Returns
    -------
    ndarray
        As :meth:`NetworkSimulator.step_block`.

    Raises
    ------
    ConfigurationError, NumericalError
        As :class:`NetworkSimulator`.
    InputDataError
        ``force`` not 1-D or non-finite.
    """
    sim = NetworkSimulator(network, dt, hold=hold, outputs=outputs, initial_state=initial_state,
                           method=method, drive=drive)
    return sim.step_block(force)
