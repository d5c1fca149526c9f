"""The healthy baseline: what an order estimate is to the diagnosis, the baseline learned from
the first estimates of a healthy run (mean and spread of the dominant order, of the
share-weighted mean order ``Σ shares_k α_k`` and of ``ln|G(jω)|`` on every excited line), and
its persistence as JSON (``fracmon-baseline/1``).  The detector that compares later estimates
with it is :mod:`~fracmon_ros.core.diagnosis.detection`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fracmon_ros.core.errors import ConfigurationError, InputDataError

__all__ = ["BASELINE_FORMAT", "Estimate", "Baseline", "BaselineLearner", "magnitude_shift_db"]


BASELINE_FORMAT = "fracmon-baseline/1"


@dataclass(frozen=True)
class Estimate:
    """What diagnosis needs of one identified window.

    Attributes
    ----------
    sample_time
        Sample time of the window's estimate (s), finite.
    dominant_order, mean_order
        Dominant and share-weighted mean order, finite.
    J
        The fit's cost.
    dominant_orders
        The dominant orders of the fit's terms (default: ``(dominant_order,)``).
    frequencies, magnitude
        The measured ``|G(jω)|`` (m/N) at ``frequencies`` (rad/s); may be empty when only the
        orders are known (then no magnitude shift can be computed).

    Raises
    ------
    InputDataError
        On construction: a non-finite order or time, or frequencies and magnitudes of different
        lengths.
    """

    sample_time: float
    dominant_order: float
    mean_order: float
    J: float = float("nan")
    dominant_orders: tuple[float, ...] = ()
    frequencies: np.ndarray = field(default_factory=lambda: np.zeros(0))
    magnitude: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        w = np.asarray(self.frequencies, dtype=float).ravel()
        m = np.asarray(self.magnitude, dtype=float).ravel()
        if w.shape != m.shape:
            raise InputDataError(f"estimate: {w.size} frequencies but {m.size} magnitudes")
        for label, value in (("dominant_order", self.dominant_order),
                             ("mean_order", self.mean_order), ("sample_time", self.sample_time)):
            if not math.isfinite(value):
                raise InputDataError(f"estimate: {label} = {value} is not finite")
        object.__setattr__(self, "frequencies", w)
        object.__setattr__(self, "magnitude", m)
        object.__setattr__(self, "dominant_orders",
                           tuple(float(q) for q in (self.dominant_orders or
                                                    (self.dominant_order,))))

    @classmethod
    def from_fit(cls, fit, sample_time: float, frequencies: np.ndarray | None = None,
                 magnitude: np.ndarray | None = None) -> Estimate:
        """From a :class:`~fracmon_ros.core.identification.fit.FitResult`.

        Parameters
        ----------
        fit
            The fit.
        sample_time
            Its window's sample time (s).
        frequencies, magnitude
            The magnitude; default: the data the fit was made to (``|fit.response|`` at
            ``fit.frequencies``).

        Returns
        -------
        Estimate
        """
        w = fit.frequencies if frequencies is None else frequencies
        m = np.abs(fit.response) if magnitude is None else magnitude
        return cls(float(sample_time), float(fit.dominant_order), float(fit.mean_order),
                   float(fit.J), tuple(fit.dominant_orders), np.asarray(w, float),
                   np.asarray(m, float))


def magnitude_shift_db(frequencies: np.ndarray, magnitude: np.ndarray,
                       ref_frequencies: np.ndarray, ref_log_magnitude: np.ndarray,
                       rtol: float = 1e-6) -> float:
    """Mean of ``20·log10(|G| / |G_ref|)`` over the lines both have (dB; > 0 = more compliant).

    Parameters
    ----------
    frequencies, magnitude
        The estimate's lines (rad/s) and ``|G|``.
    ref_frequencies, ref_log_magnitude
        The reference's lines (increasing) and the natural log of its magnitude.
    rtol
        Relative tolerance of the frequency match.

    Returns
    -------
    float
        NaN when no line matches.
    """
    w = np.asarray(frequencies, float)
    m = np.asarray(magnitude, float)
    wr = np.asarray(ref_frequencies, float)
    lr = np.asarray(ref_log_magnitude, float)
    if w.size == 0 or wr.size == 0:
        return float("nan")
    idx = np.searchsorted(wr, w)
    diffs = []
    for i, (wi, mi) in enumerate(zip(w, m, strict=True)):
        for j in (idx[i] - 1, idx[i]):
            if 0 <= j < wr.size and abs(wr[j] - wi) <= rtol * max(abs(wi), 1e-300):
                if mi > 0 and math.isfinite(mi):
                    diffs.append(math.log(mi) - lr[j])
                break
    if not diffs:
        return float("nan")
    return float(20.0 / math.log(10.0) * np.mean(diffs))


@dataclass
class Baseline:
    """The healthy reference: statistics of the first estimates of a run.

    Attributes
    ----------
    dominant_order, dominant_order_std
        Mean and standard deviation of the dominant order.
    mean_order, mean_order_std
        The same for the mean order.
    J
        Mean cost of the fits.
    frequencies, log_magnitude, log_magnitude_std
        The lines (increasing) and the mean and standard deviation of ``ln |G|`` on them.
    count
        Estimates averaged, ≥ 1.
    network
        The monitored network's name.
    sample_time
        Sample time of the last estimate (s).
    confidence
        Pooled bootstrap confidence of the baseline's orders
        (:meth:`~fracmon_ros.core.identification.uncertainty.OrderConfidence.as_dict`), if it
        was computed: the reference of the uncertainty-based shift test.

    Raises
    ------
    InputDataError
        On construction: arrays of different lengths, frequencies not increasing, or
        ``count < 1``.
    """

    dominant_order: float
    dominant_order_std: float
    mean_order: float
    mean_order_std: float
    J: float
    frequencies: np.ndarray
    log_magnitude: np.ndarray
    log_magnitude_std: np.ndarray
    count: int
    network: str = ""
    sample_time: float = float("nan")
    confidence: dict | None = None
    """Pooled bootstrap confidence of the baseline's orders
    (:meth:`~fracmon_ros.core.identification.uncertainty.OrderConfidence.as_dict`), if it was
    computed: the
    reference of the uncertainty-based shift test."""

    def __post_init__(self) -> None:
        self.frequencies = np.asarray(self.frequencies, float).ravel()
        self.log_magnitude = np.asarray(self.log_magnitude, float).ravel()
        self.log_magnitude_std = np.asarray(self.log_magnitude_std, float).ravel()
        if not (self.frequencies.shape == self.log_magnitude.shape
                == self.log_magnitude_std.shape):
            raise InputDataError("baseline: frequencies, log_magnitude and log_magnitude_std must "
                                 "have the same length")
        if self.frequencies.size and np.any(np.diff(self.frequencies) <= 0):
            raise InputDataError("baseline: frequencies must increase")
        if self.count < 1:
            raise InputDataError("baseline: needs at least one estimate")

    @classmethod
    def from_estimates(cls, estimates: Sequence[Estimate], network: str = "") -> Baseline:
        """Mean and standard deviation (ddof = 0) of the estimates' orders and log-magnitudes.

        Magnitudes are averaged on the lines of the first estimate that has any; estimates
        whose lines differ from those are ignored for the magnitude (not for the orders).

        Parameters
        ----------
        estimates
            The healthy estimates.
        network
            The network's name.

        Returns
        -------
        Baseline

        Raises
        ------
        InputDataError
            No estimates.
        """
        if not estimates:
            raise InputDataError("baseline: needs at least one estimate")
        dom = np.array([e.dominant_order for e in estimates])
        mean = np.array([e.mean_order for e in estimates])
        js = np.array([e.J for e in estimates])
        with_mag = [e for e in estimates if e.frequencies.size]
        if with_mag:
            order = np.argsort(with_mag[0].frequencies)
            w = with_mag[0].frequencies[order]
            logs = np.array([np.log(e.magnitude[np.argsort(e.frequencies)]) for e in with_mag
                             if e.frequencies.shape == w.shape
                             and np.allclose(np.sort(e.frequencies), w, rtol=1e-9)])
            lm, ls = logs.mean(axis=0), logs.std(axis=0)
        else:
            w = lm = ls = np.zeros(0)
        return cls(float(dom.mean()), float(dom.std()), float(mean.mean()), float(mean.std()),
                   float(np.nanmean(js)) if np.any(np.isfinite(js)) else float("nan"),
                   w, lm, ls, len(estimates), network, float(estimates[-1].sample_time))

    def magnitude_shift_db(self, estimate: Estimate) -> float:
        """Mean change of ``|G|`` of ``estimate`` against this baseline (dB).

        Parameters
        ----------
        estimate
            The estimate.

        Returns
        -------
        float
            :func:`magnitude_shift_db`; NaN when no line matches.
        """
        return magnitude_shift_db(estimate.frequencies, estimate.magnitude, self.frequencies,
                                  self.log_magnitude)

    def to_dict(self) -> dict:
        """JSON-ready form (see :meth:`save`).

        Returns
        -------
        dict
        """
        extra = {} if self.confidence is None else {"confidence": self.confidence}
        return {
            "format": BASELINE_FORMAT,
            "network": self.network,
            "count": self.count,
            "sample_time": self.sample_time,
            "dominant_order": self.dominant_order,
            "dominant_order_std": self.dominant_order_std,
            "mean_order": self.mean_order,
            "mean_order_std": self.mean_order_std,
            "J": self.J,
            "frequencies": self.frequencies.tolist(),
            "log_magnitude": self.log_magnitude.tolist(),
            "log_magnitude_std": self.log_magnitude_std.tolist(),
            **extra,
        }

    @classmethod
    def from_dict(cls, data: dict) -> Baseline:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        data
            A mapping as :meth:`to_dict` returns.

        Returns
        -------
        Baseline

        Raises
        ------
        InputDataError
            Not an object, another format, or a field missing or wrong (named).
        """
        if not isinstance(data, dict):
            raise InputDataError("baseline: expected a JSON object")
        if data.get("format") != BASELINE_FORMAT:
            raise InputDataError(f"baseline: format is {data.get('format')!r}, expected "
                                 f"{BASELINE_FORMAT!r}")
        try:
            return cls(float(data["dominant_order"]), float(data["dominant_order_std"]),
                       float(data["mean_order"]), float(data["mean_order_std"]),
                       float(data.get("J", float("nan"))), np.asarray(data["frequencies"], float),
                       np.asarray(data["log_magnitude"], float),
                       np.asarray(data["log_magnitude_std"], float), int(data["count"]),
                       str(data.get("network", "")),
                       float(data.get("sample_time", float("nan"))),
                       dict(data["confidence"]) if data.get("confidence") else None)
        except KeyError as exc:
            raise InputDataError(f"baseline: missing field {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            raise InputDataError(f"baseline: bad field value ({exc})") from None

    def save(self, path: str | Path) -> None:
        """Write as JSON (atomically: a temporary file renamed into place).

        Parameters
        ----------
        path
            The file.
        """
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | Path) -> Baseline:
        """Read a file written by :meth:`save`.

        Parameters
        ----------
        path
            The file.

        Returns
        -------
        Baseline

        Raises
        ------
        InputDataError
            The file cannot be read, is not JSON, or is not a baseline.
        """
        path = Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except OSError as exc:
            raise InputDataError(f"baseline file {path}: {exc.strerror}") from None
        except json.JSONDecodeError as exc:
            raise InputDataError(f"baseline file {path}: not JSON ({exc})") from None
        try:
            return cls.from_dict(data)
        except InputDataError as exc:
            raise InputDataError(f"baseline file {path}: {exc}") from None


class BaselineLearner:
    """Collects the first ``count`` estimates, then yields the :class:`Baseline`.

    Parameters
    ----------
    count
        Estimates in the baseline, ≥ 1.
    network
        The network's name.

    Raises
    ------
    ConfigurationError
        ``count < 1``.
    """

    def __init__(self, count: int, network: str = "") -> None:
        if count < 1:
            raise ConfigurationError(f"baseline estimate count {count} must be ≥ 1")
        self.count = int(count)
        self.network = network
        self.estimates: list[Estimate] = []
        self.dropped = 0
        """Estimates forgotten by :meth:`drop_first`."""

    def add(self, estimate: Estimate) -> Baseline | None:
        """Add one estimate.

        Parameters
        ----------
        estimate
            The estimate.

        Returns
        -------
        Baseline or None
            The baseline once ``count`` have been added, else None.
        """
        self.estimates.append(estimate)
        if len(self.estimates) >= self.count:
            return Baseline.from_estimates(self.estimates[: self.count], self.network)
        return None

    def drop_first(self) -> None:
        """Forget the oldest estimate (it was not of the settled network)."""
        self.dropped += 1
        del self.estimates[0]

    @property
    def remaining(self) -> int:
        """Estimates still needed."""
        return max(0, self.count - len(self.estimates))
