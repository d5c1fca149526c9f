"""The ``/diagnostics`` statuses a ``fracmon topic echo /diagnostics --json`` process printed:
shared by the tests that watch formations across simulated hosts."""

from __future__ import annotations

import json


class Diagnostics:
    """The ``/diagnostics`` statuses ``fracmon topic echo --json`` printed, in order."""

    def __init__(self, proc) -> None:
        self.proc = proc

    @staticmethod
    def parse(line: str, name: str) -> list[dict]:
        """Status ``name`` of one printed DiagnosticArray: level, message and key-values."""
        try:
            msg = json.loads(line)
        except json.JSONDecodeError:
            return []
        out = []
        for st in msg.get("status", []) if isinstance(msg, dict) else []:
            if st.get("name") == name:
                level = st["level"]  # a byte: printed as [n]
                out.append({"level": level[0] if isinstance(level, list) else int(level),
                            "message": st["message"],
                            **{kv["key"]: kv["value"] for kv in st["values"]}})
        return out

    def statuses(self, name: str) -> list[dict]:
        return [s for line in self.proc.lines() for s in self.parse(line, name)]

    def wait(self, name: str, predicate, what: str, timeout: float = 90.0) -> dict:
        """The first status ``name`` satisfying ``predicate`` (fails after ``timeout`` s)."""
        try:
            line = self.proc.wait_for(
                lambda ln: any(predicate(s) for s in self.parse(ln, name)), timeout)
        except AssertionError as exc:
            raise AssertionError(f"waiting for {what}: {exc}") from None
        return next(s for s in self.parse(line, name) if predicate(s))
