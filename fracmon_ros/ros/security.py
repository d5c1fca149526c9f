"""DDS security (SROS2) requested but not available: one line instead of a traceback.

``ROS_SECURITY_ENABLE=true`` asks rcl for DDS security (authentication, access control,
encryption) from the enclave of ``ROS_SECURITY_KEYSTORE``.  The Fast DDS of the pip ROS wheels
this project installs is built without its security plugins, so rcl fails: at ``rclpy.init``
(strategy ``Enforce`` without a usable keystore) or when the first node is created ("This Fast
DDS version doesn't have the security libraries").  :func:`security_failure` turns such an
error into one line that says so and what to do (docs/security.md); any other error is left
alone.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping

__all__ = ["init_rclpy", "report_security_failure", "security_failure", "security_requested"]


def security_requested(env: Mapping[str, str] | None = None) -> bool:
    """Whether ``ROS_SECURITY_ENABLE`` asks for DDS security (rcl reads ``true`` only)."""
    return (os.environ if env is None else env).get("ROS_SECURITY_ENABLE", "") == "true"


def security_failure(exc: BaseException, env: Mapping[str, str] | None = None) -> str | None:
    """The one line for an rcl error ``exc`` raised while security is requested, else None."""
    env = os.environ if env is None else env
    if not security_requested(env) or type(exc).__name__ != "RCLError":
        return None
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    strategy = env.get("ROS_SECURITY_STRATEGY", "") or "Permissive"
    return (f"ROS_SECURITY_ENABLE=true (strategy {strategy}, keystore "
            f"{env.get('ROS_SECURITY_KEYSTORE', '') or 'unset'}) but the middleware cannot "
            f"provide DDS security ({first}); the pip ROS wheels' Fast DDS has no security "
            "plugins: unset ROS_SECURITY_ENABLE and isolate the network instead, or run on a "
            "ROS install built with security (see docs/security.md)")


def report_security_failure(exc: BaseException, prefix: str) -> bool:
    """Print ``prefix: error: <the line>`` on stderr if ``exc`` is a security failure (then
    True: the caller exits 2), else False (the caller re-raises)."""
    line = security_failure(exc)
    if line is None:
        return False
    print(f"{prefix}: error: {line}", file=sys.stderr)
    return True


def init_rclpy(args: list[str] | None, prefix: str) -> bool:
    """``rclpy.init`` with rclpy's signal handlers off (the nodes' own stop handling); False
    (the caller exits 2) after one line on stderr when a ``--params-file`` is beyond the YAML
    limits of :mod:`fracmon_ros.limits` — checked with the bounded reader *before* rcl's own
    parser, which has no such bound, reads it — or when rcl refuses the DDS security it was asked
    for (:func:`report_security_failure`)."""
    import sys

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ..limits import LimitExceeded, load_yaml, params_files

    for path in params_files(list(args) if args is not None else sys.argv):
        try:
            load_yaml(path)
        except LimitExceeded as exc:
            print(f"{prefix}: error: --params-file {exc}", file=sys.stderr)
            return False
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:
        if not report_security_failure(exc, prefix):
            raise
        return False
    return True
