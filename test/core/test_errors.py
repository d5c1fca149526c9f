"""The typed errors: the hierarchy, and that the online monitor counts bad data and failed
computations but lets a programming error (or a bad setting) propagate."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import blocks_of, tree_plan, tree_response

import fracmon_ros.core.online.monitor as monitor_module
from fracmon_ros.bagio.errors import BagError
from fracmon_ros.core.errors import (
    DATA_FAILURES,
    ConfigurationError,
    FracmonError,
    InputDataError,
    NumericalError,
)
from fracmon_ros.core.identification.fit import check_frequency_response, order_grid
from fracmon_ros.core.networks.damage import parse_damage
from fracmon_ros.core.online.monitor import MonitorConfig, OrderMonitor
from fracmon_ros.errors import UsageError

DT = 0.01
BLOCK = 500


# -- the hierarchy --------------------------------------------------------------------------------

@pytest.mark.parametrize("cls", [InputDataError, ConfigurationError, NumericalError])
def test_core_errors_are_fracmon_errors_and_value_errors(cls):
    assert issubclass(cls, FracmonError) and issubclass(cls, ValueError)


def test_usage_and_bag_errors_join_the_family():
    assert issubclass(UsageError, FracmonError) and not issubclass(UsageError, ValueError)
    assert issubclass(BagError, InputDataError)


def test_data_failures_are_data_and_numerics_only():
    assert set(DATA_FAILURES) == {InputDataError, NumericalError, np.linalg.LinAlgError,
                                  FloatingPointError}
    assert not any(issubclass(ConfigurationError, c) for c in DATA_FAILURES)


def test_core_raises_the_typed_errors():
    with pytest.raises(InputDataError, match="finite and non-zero"):
        check_frequency_response([1.0, 2.0], [1.0, np.nan])
    with pytest.raises(ConfigurationError, match="resolution -1 must be positive"):
        order_grid("-1", "2")
    with pytest.raises(ConfigurationError, match="brackets"):
        parse_damage("[spring:1:1=0.1]")


# -- the monitor ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def plan():
    return tree_plan(10 ** (np.arange(16) / 8 - 0.5), DT)


@pytest.fixture(scope="module")
def blocks(plan):
    """Blocks of the healthy tree over 2.5 excitation periods (two one-period windows)."""
    total = (int(2.5 * plan.samples_per_period) // BLOCK) * BLOCK
    return blocks_of(*tree_response(plan, total), DT, BLOCK, source="test")


def _monitor(plan, **kw) -> OrderMonitor:
    config = dict(bootstrap_samples=0, auto_band=False, hops=1)
    config.update(kw)
    monitor = OrderMonitor(MonitorConfig.of(**config))
    assert monitor.set_plan(plan, plan_id=1)
    return monitor


def _raiser(exc: BaseException):
    def fail(*args, **kwargs):
        raise exc
    return fail


def test_the_unpatched_monitor_estimates(plan, blocks):
    monitor = _monitor(plan)
    estimates = [e for b in blocks for e in monitor.push(b).estimates]
    assert estimates and monitor.counters["fit_failures"] == 0


@pytest.mark.parametrize("exc", [InputDataError("bad data"), NumericalError("no convergence"),
                                 np.linalg.LinAlgError("singular"), FloatingPointError("overflow")])
def test_a_data_failure_of_the_fit_is_counted(plan, blocks, monkeypatch, exc):
    monkeypatch.setattr(monitor_module, "fit_fractional_model", _raiser(exc))
    monitor = _monitor(plan)
    estimates = [e for b in blocks for e in monitor.push(b).estimates]
    assert not estimates and monitor.counters["fit_failures"] >= 1


@pytest.mark.parametrize("exc", [TypeError("bug"), ZeroDivisionError("bug"), KeyError("bug"),
                                 ValueError("untyped"), ConfigurationError("bad setting")])
def test_a_bug_in_the_fit_propagates_from_push(plan, blocks, monkeypatch, exc):
    monkeypatch.setattr(monitor_module, "fit_fractional_model", _raiser(exc))
    monitor = _monitor(plan)
    with pytest.raises(type(exc)):
        for b in blocks:
            monitor.push(b)
    assert monitor.counters["fit_failures"] == 0


def test_a_bug_in_the_fit_propagates_from_estimate(plan, blocks, monkeypatch):
    monitor = _monitor(plan)
    for b in blocks:
        monitor.ingest(b)
    monkeypatch.setattr(monitor_module, "fit_fractional_model", _raiser(KeyError("bug")))
    with pytest.raises(KeyError):
        monitor.estimate()


def test_confidence_failures_counted_but_bugs_propagate(plan, blocks, monkeypatch):
    monkeypatch.setattr(monitor_module, "order_confidence", _raiser(NumericalError("no fit")))
    monitor = _monitor(plan, bootstrap_samples=10)
    estimates = [e for b in blocks for e in monitor.push(b).estimates]
    assert estimates and all(e.confidence is None for e in estimates)
    assert monitor.counters["confidence_failures"] == len(estimates)
    monkeypatch.setattr(monitor_module, "order_confidence", _raiser(ZeroDivisionError("bug")))
    monitor = _monitor(plan, bootstrap_samples=10)
    with pytest.raises(ZeroDivisionError):
        for b in blocks:
            monitor.push(b)
