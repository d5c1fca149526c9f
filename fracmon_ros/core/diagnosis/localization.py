"""Damage localisation and severity: which single component, by how much, and how sure.

For a measured response ``Ĝ(jω_i)`` with per-line noise (relative magnitude 1-σ ``σ_m,i`` and
phase 1-σ ``σ_φ,i``, as :class:`~fracmon_ros.core.measurement.frf.FrequencyResponse` reports them)
every
candidate component ``c`` of the nominal network is given a free factor ``f`` (new constant over
nominal) and fitted by weighted least squares on the complex logarithm, i.e. the Gaussian
log-likelihood of the small-noise model ``ln Ĝ = ln G + σ_m ε₁ + j σ_φ ε₂``:

    χ²_c(f) = Σ_i [ (ln|G_c(jω_i; f)| − ln|Ĝ_i|)² / σ_m,i² + (∠(G_c/Ĝ)_i)² / σ_φ,i² ],        (1)

minimised over ``log f ∈ [log 1e−4, log 1e4]`` (a grid of ``grid_points`` log-spaced factors,
then golden-section refinement in the bracketing grid cells, all candidates at once).

**Exact response of one damaged component, fast.**  Every step of the tree recursion (Leyden
2018, eq. 3.1) and of the ladder recursion is a Möbius map of the admittance below it:
``Y ↦ A + y Y/(y + Y)``.  A factor ``f`` on one element enters its own node's admittance as a
Möbius map of ``f`` too, so per line the compliance is a Möbius function of the factor,

    G_c(jω; f) = (M₀₀ f + M₀₁) / (M₁₀ f + M₁₁),                                            (2)

with a 2×2 matrix ``M_c(ω)`` composed once per candidate along its root path (O(layers) for the
tree, O(pair) for the ladder).  Evaluating (1) for all 254 components of the 7-layer tree at all
factors is then array arithmetic; the cost of localisation no longer depends on the recursion.

**Ranking.**  Candidates are ranked by ``χ²_c`` at their best factor.  All candidates have one
free parameter, so Akaike weights (Burnham & Anderson, *Model Selection and Multimodel
Inference*, 2nd ed. 2002, §2.9) reduce to the normalised relative likelihoods

    L_c = exp(−½ Δχ²_c) / Σ_c' exp(−½ Δχ²_c'),   Δχ²_c = χ²_c − min_c' χ²_c',                 (3)

i.e. the probability of each component *given* that exactly one is damaged.  Whether anything is
damaged at all is the ``evidence`` ``χ²_healthy − min χ²_c`` (a likelihood-ratio statistic, ≈ χ²
with one degree of freedom when the network is healthy).  The factor's 1-σ interval comes from
the Fisher information of ``u = ln f``, ``I = Σ_i (Re ∂_u ln G_i/σ_m,i)² + (Im ∂_u ln G_i/σ_φ,i)²``.

**Identifiability.**  The dissertation notes that non-critical components barely change the
response.  For every candidate we report its largest possible *weakening* effect in noise units,

    E_c = max_{f ∈ [1e−4, 1]} √( χ² between G_c(f) and the healthy G ),                        (4)

and call it "not identifiable from this sensor" when ``E_c < identifiable_sigma`` (default 3):
even its complete removal would hide in the measurement noise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.networks.admittance import element_admittance, series
from fracmon_ros.core.networks.damage import parse_damage
from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance
from fracmon_ros.core.networks.model import network_model
from fracmon_ros.core.networks.tree import TreeSpec

__all__ = [
    "CandidateSet",
    "Candidate",
    "Identifiability",
    "Localization",
    "candidate_set",
    "identifiability",
    "localize",
    "FACTOR_BOUNDS",
]

FACTOR_BOUNDS = (1e-4, 1e4)
"""Factor search range of the one-dimensional fits (new constant over nominal)."""

_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


# --------------------------------------------------------------------------- Möbius algebra
def _mat(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Per-line 2×2 matrices ``[[a, b], [c, d]]``, shape (nf, 2, 2)."""
    shape = np.broadcast_shapes(np.shape(a), np.shape(b), np.shape(c), np.shape(d))
    out = np.empty(shape + (2, 2), dtype=complex)
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = a, b, c, d
    return out


def _normalise(m: np.ndarray) -> np.ndarray:
    """Rescale each per-line matrix (projective: the map is unchanged) to stay finite."""
    return m / np.abs(m).max(axis=(-2, -1), keepdims=True)


def _add(a: np.ndarray) -> np.ndarray:
    """``Y ↦ Y + a``."""
    one = np.ones_like(a)
    return _mat(one, a, np.zeros_like(a), one)


def _series_with(y: np.ndarray) -> np.ndarray:
    """``Y ↦ y Y / (y + Y)`` (element ``y`` in series with the admittance ``Y`` below it)."""
    return _mat(y, np.zeros_like(y), np.ones_like(y), y)


def _factor_in_series(y: np.ndarray, h1: np.ndarray, h2: np.ndarray) -> np.ndarray:
    """``f ↦ f y H / (f y + H)`` with ``H = h1/h2`` in homogeneous form (``h2 = 0``: ground)."""
    return _mat(y * h1, np.zeros_like(y), y * h2, h1)


def _homogeneous(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(h, 1)``, or ``(1, 0)`` where ``h`` is infinite (the immobile ground)."""
    inf = np.isinf(h)
    return np.where(inf, 1.0, h).astype(complex), np.where(inf, 0.0, 1.0).astype(complex)


_INVERT = np.array([[0, 1], [1, 0]], dtype=complex)


# --------------------------------------------------------------------------- candidate sets
@dataclass(frozen=True, eq=False)
class CandidateSet:
    """Möbius coefficients (2) of every candidate: ``G_c(f) = (M₀₀ f + M₀₁)/(M₁₀ f + M₁₁)``.

    Attributes
    ----------
    components
        The candidates, in damage syntax.
    critical
        Per candidate: on the critical path.
    frequencies
        The lines (rad/s).
    matrices
        Shape (candidates, lines, 2, 2).
    healthy
        The nominal response at the lines.
    """

    components: tuple[str, ...]
    critical: np.ndarray
    frequencies: np.ndarray
    matrices: np.ndarray
    healthy: np.ndarray
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def response(self, factors: np.ndarray | float) -> np.ndarray:
        """``G_c(jω_i; f)`` of every candidate.

        Parameters
        ----------
        factors
            One factor for all, shape (C,) or shape (C, F).

        Returns
        -------
        ndarray of complex
            (C, nf), or (C, F, nf) for factors of shape (C, F); ``f = ∞`` gives the limit M₀₀/M₁₀.
        """
        f = np.asarray(factors, dtype=float)
        m = self.matrices
        if f.ndim == 0:
            f = np.full(len(self.components), float(f))
        if f.ndim == 1:
            fe = f[:, None]
            num, den = m[..., 0, 0] * fe + m[..., 0, 1], m[..., 1, 0] * fe + m[..., 1, 1]
        else:
            fe = f[:, :, None]
            num = m[:, None, :, 0, 0] * fe + m[:, None, :, 0, 1]
            den = m[:, None, :, 1, 0] * fe + m[:, None, :, 1, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            out = num / den
        rigid = np.isinf(fe)
        if rigid.any():  # f = ∞ (rigid element): the limit M₀₀/M₁₀
            limit = m[..., 0, 0] / m[..., 1, 0] if f.ndim == 1 else (
                m[:, None, :, 0, 0] / m[:, None, :, 1, 0])
            out = np.where(rigid, limit, out)
        return out

    def log_derivative(self, factors: np.ndarray) -> np.ndarray:
        """``∂ ln G_c / ∂ ln f`` at one factor per candidate.

        Parameters
        ----------
        factors
            Shape (C,).

        Returns
        -------
        ndarray of complex
            Shape (C, nf).
        """
        f = np.asarray(factors, dtype=float)[:, None]
        m = self.matrices
        return f * (m[..., 0, 0] / (m[..., 0, 0] * f + m[..., 0, 1])
                    - m[..., 1, 0] / (m[..., 1, 0] * f + m[..., 1, 1]))


def candidate_set(spec: TreeSpec | LadderSpec, w: np.ndarray,
                  components: Sequence[str] | None = None, pairs: int = 50) -> CandidateSet:
    """Compose the Möbius matrices (2) of the candidates of a nominal network.

    Parameters
    ----------
    spec
        The nominal network (its own ``damage`` must be empty).
    w
        The lines (rad/s), finite and positive.
    components
        The candidates; default
        :meth:`~fracmon_ros.core.networks.model.NetworkModel.candidates`.
    pairs
        Ladder pairs of the default candidates.

    Returns
    -------
    CandidateSet

    Raises
    ------
    InputDataError
        Frequencies not a 1-D array of finite positive values.
    ConfigurationError
        A damaged spec, no candidates, or a component the network does not have.
    """
    w = np.atleast_1d(np.asarray(w, dtype=float))
    if w.ndim != 1 or np.any(~np.isfinite(w)) or np.any(w <= 0):
        raise InputDataError("frequencies must be a 1-D array of finite positive values (rad/s)")
    model = network_model(spec)
    if spec.damage:
        raise ConfigurationError(
            "candidate_set needs the nominal (healthy) network: its spec has damage "
            + ", ".join(map(str, spec.damage)))
    names = list(model.candidates(pairs) if components is None else components)
    if not names:
        raise ConfigurationError("no candidate components")
    s = 1j * w
    if isinstance(spec, TreeSpec):
        mats, healthy = _tree_matrices(spec, s, names)
    else:
        mats, healthy = _ladder_matrices(spec, s, names)
    # on the ladder every component is on the force path; the identifiability report says how
    # much each one matters
    critical = model.critical()
    return CandidateSet(tuple(names), np.array([n in critical for n in names]), w, mats,
                        healthy)


def _parse_component(name: str, width: int) -> tuple[str, tuple[int, ...]]:
    d = parse_damage(f"{name}=1")
    if len(d.address) != width:
        raise ConfigurationError(f"component {name!r}: expected {d.element}:" +
                                 (":".join(["LAYER", "INDEX"]) if width == 2 else "P"))
    return d.element, d.address


def _tree_matrices(spec: TreeSpec, s: np.ndarray,
                   names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    n = spec.layers
    y = {"spring": element_admittance("spring", spec.k, s),
         "damper": element_admittance("damper", spec.b, s)}
    m = spec.layer_masses
    # healthy[i]: admittance of a healthy node of layer i (1-based), healthy[n+1] = ground (∞)
    healthy: dict[int, np.ndarray] = {n + 1: np.full(s.shape, np.inf, dtype=complex)}
    for i in range(n, 0, -1):
        below = healthy[i + 1]
        healthy[i] = m[i - 1] * s**2 + series(y["spring"], below) + series(y["damper"], below)
    # rest[(layer, element)]: the node's admittance without `element`'s branch
    rest = {(layer, e): m[layer - 1] * s**2 + series(y[o], healthy[layer + 1])
            for layer in range(1, n + 1) for e, o in (("spring", "damper"), ("damper", "spring"))}
    # step[layer][v]: from a layer-(layer+1) child hanging from branch v (0 spring, 1 damper)
    step = {layer: np.stack([_normalise(_add(rest[(layer, v)]) @ _series_with(y[v]))
                             for v in ("spring", "damper")]) for layer in range(1, n)}
    parsed = []
    for name in names:
        element, (layer, index) = _parse_component(name, 2)
        if not (1 <= layer <= n and 1 <= index <= 2 ** (layer - 1)):
            raise ConfigurationError(f"component {name!r} is not in a {n}-layer tree (layer 1…{n}, "
                                     f"index 1…2^(layer−1))")
        parsed.append((element, layer, index))
    out = np.empty((len(names),) + s.shape + (2, 2), dtype=complex)
    for layer in sorted({p[1] for p in parsed}):
        rows = [i for i, p in enumerate(parsed) if p[1] == layer]
        h1, h2 = _homogeneous(healthy[layer + 1])
        local = {e: _normalise(_add(rest[(layer, e)]) @ _factor_in_series(y[e], h1, h2))
                 for e in ("spring", "damper")}
        mats = np.stack([local[parsed[i][0]] for i in rows])          # (C_l, nf, 2, 2)
        idx = np.array([parsed[i][2] for i in rows])
        for lay in range(layer - 1, 0, -1):
            via = (idx % 2 == 0).astype(int)                            # odd index: spring child
            mats = _normalise(step[lay][via] @ mats)
            idx = (idx + 1) // 2
        out[rows] = _normalise(_INVERT @ mats)
    with np.errstate(divide="ignore"):
        return out, 1.0 / healthy[1]


def _ladder_matrices(spec: LadderSpec, s: np.ndarray,
                     names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    parsed = [_parse_component(name, 1) for name in names]
    n = spec.vehicles
    for name, (element, (p,)) in zip(names, parsed, strict=True):
        top = n - 1 if element == "spring" else n
        if not 1 <= p <= top:
            raise ConfigurationError(f"component {name!r}: {element} {p} is outside 1…{top} of a "
                                     f"{n}-vehicle ladder")
    deepest = max(p for _, (p,) in parsed)
    m = spec.vehicle_masses
    k = element_admittance("spring", spec.k, s)
    a = [m[p - 1] * s**2 + element_admittance("damper", spec.b, s) for p in range(1, n + 1)]
    # tail[p] = admittance looking into vehicle p (healthy), for p = 1 … deepest + 1
    tail: dict[int, np.ndarray] = {}
    start = deepest + 1
    if start <= n:
        rest = LadderSpec(n - start + 1, spec.k, spec.b, m[start - 1:])
        with np.errstate(divide="ignore"):
            tail[start] = 1.0 / ladder_compliance(rest, s.imag)
    for p in range(min(start - 1, n), 0, -1):
        tail[p] = a[p - 1] if p == n else a[p - 1] + series(k, tail[p + 1])
    # upstream[p] maps the admittance into vehicle p to the input admittance (vehicle 1)
    upstream = {1: np.broadcast_to(np.eye(2, dtype=complex), s.shape + (2, 2))}
    for p in range(2, deepest + 1):
        q = p - 1
        upstream[p] = _normalise(upstream[q] @ _mat(a[q - 1] + k, a[q - 1] * k,
                                                     np.ones_like(k), k))
    mats = []
    for element, (p,) in parsed:
        base = m[p - 1] * s**2
        if element == "damper":
            rest = base if p == n else base + series(k, tail[p + 1])
            local = _mat(element_admittance("damper", spec.b, s), rest, np.zeros_like(s),
                         np.ones_like(s))
        else:
            t = tail[p + 1]
            ap = a[p - 1]
            local = _mat(k * (ap + t), ap * t, k, t)
        mats.append(_normalise(_INVERT @ upstream[p] @ local))
    with np.errstate(divide="ignore"):
        return np.stack(mats), 1.0 / tail[1]


# --------------------------------------------------------------------------- the search
def _chi2(model: np.ndarray, inv_g: np.ndarray, inv_m: np.ndarray,
          inv_p: np.ndarray) -> np.ndarray:
    """Eq. (1) along the last axis, from ``ρ = G_model/Ĝ``: ``ln|ρ|`` and ``∠ρ`` (in (−π, π]);
    non-finite model values count as infinitely bad."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio = model * inv_g
        re, im = ratio.real, ratio.imag
        log_mag = 0.5 * np.log(re * re + im * im) * inv_m
        phase = np.arctan2(im, re) * inv_p
        out = np.sum(log_mag * log_mag + phase * phase, axis=-1)
    return np.where(np.isfinite(out), out, np.inf)


@dataclass(frozen=True)
class Candidate:
    """One component's best single-damage explanation of the data.

    Attributes
    ----------
    component
        The component.
    factor
        The best factor.
    chi2
        ``χ²`` (1) at that factor.
    likelihood
        Relative likelihood ``exp(−Δχ²/2)``, normalised over the candidates.
    critical
        On the critical path.
    factor_low, factor_high
        1-σ interval of the factor from the Fisher information of ``ln f`` (clipped to bounds).
    """

    component: str
    factor: float
    chi2: float
    likelihood: float
    critical: bool
    factor_low: float
    factor_high: float
    """1-σ interval of the factor from the Fisher information of ``ln f`` (clipped to bounds)."""

    def as_dict(self) -> dict:
        """Plain-Python description.

        Returns
        -------
        dict
        """
        return {"component": self.component, "factor": self.factor,
                "likelihood": self.likelihood, "chi2": self.chi2, "critical": self.critical,
                "factor_interval": [self.factor_low, self.factor_high]}


@dataclass(frozen=True)
class Identifiability:
    """Largest weakening effect of one component, eq. (4), in noise standard deviations.

    Attributes
    ----------
    component
        The component.
    critical
        On the critical path.
    max_effect_sigma
        ``E_c`` of eq. (4).
    identifiable
        ``E_c`` at or above the threshold.
    """

    component: str
    critical: bool
    max_effect_sigma: float
    identifiable: bool

    def as_dict(self) -> dict:
        """Plain-Python description.

        Returns
        -------
        dict
        """
        return {"component": self.component, "critical": self.critical,
                "max_effect_sigma": self.max_effect_sigma, "identifiable": self.identifiable}


@dataclass
class Localization:
    """Every candidate ranked by fit (best first), the healthy fit and the identifiability.

    Attributes
    ----------
    candidates
        Ranked, best first.
    healthy_chi2
        ``χ²`` of the nominal network.
    lines
        Lines fitted.
    identifiability
        Per candidate (eq. 4).
    identifiable_sigma
        The identifiability threshold (σ).
    notes
        Notes on the result (ambiguity, an unidentifiable best candidate, …).
    """

    candidates: list[Candidate]
    healthy_chi2: float
    lines: int
    identifiability: list[Identifiability]
    identifiable_sigma: float
    notes: list[str] = field(default_factory=list)

    @property
    def best(self) -> Candidate:
        """The best candidate."""
        return self.candidates[0]

    @property
    def evidence(self) -> float:
        """``χ²_healthy − χ²_best`` (≥ 0): ≈ χ²(1) for a healthy network, large when damaged."""
        return max(0.0, float(self.healthy_chi2 - self.candidates[0].chi2))

    def top(self, count: int = 3) -> list[Candidate]:
        """The ``count`` best candidates.

        Parameters
        ----------
        count
            How many.

        Returns
        -------
        list of Candidate
        """
        return self.candidates[:count]

    def rank_of(self, component: str) -> int:
        """1-based rank of ``component``.

        Parameters
        ----------
        component
            The component.

        Returns
        -------
        int

        Raises
        ------
        ConfigurationError
            ``component`` was not a candidate.
        """
        for i, c in enumerate(self.candidates):
            if c.component == component:
                return i + 1
        raise ConfigurationError(f"{component!r} was not a candidate")

    def candidate(self, component: str) -> Candidate:
        """The candidate of ``component``.

        Parameters
        ----------
        component
            The component.

        Returns
        -------
        Candidate

        Raises
        ------
        ConfigurationError
            ``component`` was not a candidate.
        """
        return self.candidates[self.rank_of(component) - 1]

    def as_dict(self, top: int = 3, all_identifiability: bool = True) -> dict:
        """Plain-Python description.

        Parameters
        ----------
        top
            Candidates included.
        all_identifiability
            Include the identifiability of every candidate (else an empty list).

        Returns
        -------
        dict
        """
        ident = self.identifiability
        return {
            "candidates": [c.as_dict() for c in self.top(top)],
            "healthy_chi2": self.healthy_chi2,
            "best_chi2": self.best.chi2,
            "evidence": self.evidence,
            "lines": self.lines,
            "identifiable_sigma": self.identifiable_sigma,
            "identifiable_count": sum(i.identifiable for i in ident),
            "candidate_count": len(ident),
            "identifiability": [i.as_dict() for i in ident] if all_identifiability else [],
            "notes": list(self.notes),
        }


def _golden_refine(objective, lo: np.ndarray, hi: np.ndarray,
                   iterations: int) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised golden-section search of ``objective(u) -> values`` on ``[lo, hi]``."""
    a, b = lo.copy(), hi.copy()
    c = b - _GOLDEN * (b - a)
    d = a + _GOLDEN * (b - a)
    fc, fd = objective(c), objective(d)
    for _ in range(iterations):
        left = fc < fd
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        new_c = np.where(left, b - _GOLDEN * (b - a), d)
        new_d = np.where(left, c, a + _GOLDEN * (b - a))
        f_old_c, f_old_d = fc, fd
        c, d = new_c, new_d
        probe = np.where(left, c, d)
        fp = objective(probe)
        fc = np.where(left, fp, f_old_d)
        fd = np.where(left, f_old_c, fp)
    u = np.where(fc < fd, c, d)
    return u, np.minimum(fc, fd)


def _check_noise(g: np.ndarray, std: np.ndarray | float, name: str) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(std, dtype=float), g.shape)
    if np.any(~np.isfinite(arr)) or np.any(arr <= 0):
        raise InputDataError(
            f"{name} must be finite and positive at every line (a noise-free "
            "response has no likelihood: give the noise level the data would have)")
    return arr


def localize(w: np.ndarray, g: np.ndarray, magnitude_std: np.ndarray | float,
             phase_std: np.ndarray | float, spec: TreeSpec | LadderSpec | None = None,
             components: Sequence[str] | None = None, pairs: int = 50,
             bounds: tuple[float, float] = FACTOR_BOUNDS, grid_points: int = 81,
             refine_iterations: int = 40, identifiable_sigma: float = 3.0,
             candidates: CandidateSet | None = None) -> Localization:
    """Rank single-component damages of the nominal ``spec`` by how well they explain ``g``.

    Parameters
    ----------
    w, g:
        Measured lines (rad/s) and complex response ``X/F``.
    magnitude_std, phase_std:
        Per-line relative 1-σ of ``|G|`` and 1-σ of ``∠G`` (rad): the weights of eq. (1).
    spec:
        The nominal (healthy) tree or ladder; or pass a precomputed ``candidates`` set
        (:func:`candidate_set`, reusable for every estimate on the same lines).
    components:
        Candidate components (default: all of the tree, or ladder pairs 1 … ``pairs``).
    bounds, grid_points, refine_iterations:
        Factor range, the log-spaced grid of the first pass (default 0.1 decade), golden-section
        iterations in the two grid cells around its best point.
    identifiable_sigma:
        Threshold of eq. (4) below which a component is reported not identifiable.
    candidates:
        A precomputed :func:`candidate_set` (instead of ``spec``).

    Returns
    -------
    Localization

    Raises
    ------
    InputDataError
        Lines and response not 1-D of one length, a response not finite and non-zero, bad
        noise levels, or a candidate set built for other frequencies.
    ConfigurationError
        Bad ``bounds`` or ``grid_points``, neither ``spec`` nor ``candidates``, or
        candidates the network does not have.
    """
    w = np.atleast_1d(np.asarray(w, dtype=float))
    g = np.atleast_1d(np.asarray(g, dtype=complex))
    if w.shape != g.shape or w.ndim != 1:
        raise InputDataError(
            f"frequencies {w.shape} and response {g.shape} must be 1-D, same length")
    if np.any(~np.isfinite(g)) or np.any(g == 0):
        raise InputDataError("response must be finite and non-zero at every line")
    lo_f, hi_f = (float(b) for b in bounds)
    if not 0 < lo_f < 1 < hi_f < np.inf:
        raise ConfigurationError(f"bounds {bounds}: need 0 < low < 1 < high < inf")
    if grid_points < 3:
        raise ConfigurationError(f"grid_points {grid_points} must be ≥ 3")
    if candidates is None:
        if spec is None:
            raise ConfigurationError("give the nominal network spec or a precomputed candidate set")
        candidates = candidate_set(spec, w, components, pairs)
    elif candidates.frequencies.shape != w.shape or not np.allclose(candidates.frequencies, w):
        raise InputDataError("the candidate set was built for other frequencies")
    inv_m = 1.0 / _check_noise(g, magnitude_std, "magnitude_std")
    inv_p = 1.0 / _check_noise(g, phase_std, "phase_std")
    inv_g = 1.0 / g

    u_grid = np.linspace(np.log(lo_f), np.log(hi_f), grid_points)
    chi_grid = _chi2(candidates.response(np.exp(np.broadcast_to(
        u_grid, (len(candidates.components), grid_points)))), inv_g, inv_m, inv_p)
    best = np.argmin(chi_grid, axis=1)
    step = u_grid[1] - u_grid[0]
    lo = np.maximum(u_grid[best] - step, u_grid[0])
    hi = np.minimum(u_grid[best] + step, u_grid[-1])

    def objective(u: np.ndarray) -> np.ndarray:
        return _chi2(candidates.response(np.exp(u)), inv_g, inv_m, inv_p)

    u_best, chi_best = _golden_refine(objective, lo, hi, refine_iterations)
    grid_best = chi_grid[np.arange(best.size), best]
    take_grid = grid_best < chi_best
    u_best = np.where(take_grid, u_grid[best], u_best)
    chi_best = np.where(take_grid, grid_best, chi_best)

    # Fisher information of u = ln f → 1-σ factor interval
    dlog = candidates.log_derivative(np.exp(u_best))
    info = np.sum((dlog.real * inv_m) ** 2 + (dlog.imag * inv_p) ** 2, axis=1)
    with np.errstate(divide="ignore"):
        sigma_u = np.where(info > 0, 1.0 / np.sqrt(info), np.inf)
    u_lo = np.maximum(u_best - sigma_u, np.log(lo_f))
    u_hi = np.minimum(u_best + sigma_u, np.log(hi_f))
    delta = chi_best - chi_best.min()
    weights = np.exp(-0.5 * delta)
    weights /= weights.sum()
    healthy_chi2 = float(_chi2(candidates.healthy, inv_g, inv_m, inv_p))

    order = np.lexsort((np.arange(delta.size), chi_best))
    ranked = []
    for i in order:
        f = float(np.exp(u_best[i]))
        ranked.append(Candidate(
            candidates.components[i], f, float(chi_best[i]), float(weights[i]),
            bool(candidates.critical[i]),
            float(np.exp(u_lo[i])), float(np.exp(u_hi[i]))))
    ident = identifiability(candidates, magnitude_std=1.0 / inv_m, phase_std=1.0 / inv_p,
                            bounds=(lo_f, 1.0), threshold=identifiable_sigma)
    loc = Localization(ranked, healthy_chi2, int(w.size), ident, float(identifiable_sigma))
    loc.notes = _notes(loc)
    return loc


def identifiability(candidates: CandidateSet, magnitude_std: np.ndarray | float,
                    phase_std: np.ndarray | float, bounds: tuple[float, float] = (1e-4, 1.0),
                    threshold: float = 3.0, grid_points: int = 41) -> list[Identifiability]:
    """Eq. (4): the largest effect (in σ) of weakening each candidate within ``bounds``.

    Parameters
    ----------
    candidates
        The candidate set.
    magnitude_std, phase_std
        Per-line relative 1-σ of ``|G|`` and 1-σ of ``∠G`` (rad).
    bounds
        Factor range of the weakening.
    threshold
        ``E_c`` from which a component is identifiable.
    grid_points
        Log-spaced factors evaluated.

    Returns
    -------
    list of Identifiability
        One per candidate (cached per noise level on the candidate set).

    Raises
    ------
    InputDataError
        Noise levels not positive and finite, or of the wrong length.
    """
    g0 = candidates.healthy
    inv_m = 1.0 / _check_noise(g0, magnitude_std, "magnitude_std")
    inv_p = 1.0 / _check_noise(g0, phase_std, "phase_std")
    key = (inv_m.tobytes(), inv_p.tobytes(), tuple(bounds), float(threshold), int(grid_points))
    if key in candidates._cache:  # the report depends on the noise only, not on the data
        return candidates._cache[key]
    f = np.exp(np.linspace(np.log(bounds[0]), np.log(bounds[1]), grid_points))
    chi = _chi2(candidates.response(np.broadcast_to(f, (len(candidates.components), f.size))),
                1.0 / g0, inv_m, inv_p)
    effect = np.sqrt(np.max(np.where(np.isfinite(chi), chi, 0.0), axis=1))
    report = [Identifiability(name, bool(crit), float(e), bool(e >= threshold))
              for name, crit, e in zip(candidates.components, candidates.critical, effect,
                                       strict=True)]
    if len(candidates._cache) > 16:
        candidates._cache.clear()
    candidates._cache[key] = report
    return report


def _notes(loc: Localization) -> list[str]:
    notes = []
    ident = {i.component: i for i in loc.identifiability}
    n_ident = sum(i.identifiable for i in loc.identifiability)
    non_crit = [i for i in loc.identifiability if not i.critical]
    hidden = [i for i in non_crit if not i.identifiable]
    note = (f"{n_ident} of {len(loc.identifiability)} candidate components can change the "
            f"response by ≥ {loc.identifiable_sigma:g} σ when weakened (factor 1e-4 … 1)")
    if non_crit:
        note += (f"; {len(hidden)} of {len(non_crit)} non-critical components cannot: they are "
                 "not identifiable from this sensor")
    notes.append(note)
    if loc.evidence < 9.0:  # Δχ² < 9: below 3 σ for one parameter
        notes.append(f"no clear damage: the healthy network fits almost as well "
                     f"(χ²_healthy − χ²_best = {loc.evidence:.3g}); the ranking is not meaningful")
    for c in loc.top(3):
        i = ident[c.component]
        if not i.identifiable:
            notes.append(f"{c.component} is not identifiable from this sensor (largest effect "
                         f"{i.max_effect_sigma:.2g} σ): its factor {c.factor:.3g} is not "
                         "an estimate")
    best = loc.best
    if not best.critical and ident[best.component].identifiable:
        notes.append(f"best candidate {best.component} is non-critical (effect up to "
                     f"{ident[best.component].max_effect_sigma:.3g} σ)")
    if best.factor_high / max(best.factor_low, 1e-300) > 2.0:
        notes.append(f"the factor of {best.component} is poorly determined "
                     f"(1-σ {best.factor_low:.3g} … {best.factor_high:.3g})")
    return notes
