"""The ``/diagnostics`` statuses a ``fracmon topic echo /diagnostics --json`` process printed:
shared by the tests that watch formations across simulated hosts.

Each printed line (one DiagnosticArray, tens of kB with a host's hundreds of statuses) is parsed
once, into statuses by name, as it is first looked at: a test that waits for each of a hundred
formations in turn must not parse the whole output again for each (it did: the test process then
took more CPU than any formation host of the graph it watched)."""

from __future__ import annotations

import json
import time


class Diagnostics:
    """The ``/diagnostics`` statuses ``fracmon topic echo --json`` printed, in order."""

    def __init__(self, proc) -> None:
        self.proc = proc
        self._lines = 0  # lines of the output parsed so far
        self._by_name: dict[str, list[tuple[int, dict]]] = {}  # name → (line, status)

    @staticmethod
    def parse(line: str, name: str | None = None) -> list[dict]:
        """Statuses of one printed DiagnosticArray (those named ``name``, or all with their
        ``name``): level, message and key-values."""
        try:
            msg = json.loads(line)
        except json.JSONDecodeError:
            return []
        out = []
        for st in msg.get("status", []) if isinstance(msg, dict) else []:
            if name is None or st.get("name") == name:
                level = st["level"]  # a byte: printed as [n]
                out.append({"level": level[0] if isinstance(level, list) else int(level),
                            "message": st["message"],
                            **({"name": st["name"]} if name is None else {}),
                            **{kv["key"]: kv["value"] for kv in st["values"]}})
        return out

    def update(self) -> int:
        """Parse the lines printed since the last call; the number of lines parsed in all."""
        lines = self.proc.lines()
        for k in range(self._lines, len(lines)):
            for status in self.parse(lines[k]):
                self._by_name.setdefault(status.pop("name"), []).append((k, status))
        self._lines = len(lines)
        return self._lines

    def statuses(self, name: str, since: int = 0) -> list[dict]:
        """Every status ``name`` printed so far, in order (from output line ``since`` on)."""
        self.update()
        return [s for k, s in self._by_name.get(name, []) if k >= since]

    def wait(self, name: str, predicate, what: str, timeout: float = 90.0,
             since: int = 0) -> dict:
        """The first status ``name`` (from output line ``since`` on) satisfying ``predicate``
        (fails after ``timeout`` s, or when the echo ended)."""
        deadline = time.monotonic() + timeout
        checked = 0  # statuses of ``name`` already tried
        while True:
            self.update()
            seen = self._by_name.get(name, [])
            for k, status in seen[checked:]:
                if k >= since and predicate(status):
                    return status
            checked = len(seen)
            if self.proc.popen.poll() is not None:
                self.update()
                if len(self._by_name.get(name, [])) == checked:
                    raise AssertionError(f"waiting for {what}: the echo ended "
                                         f"(exit {self.proc.popen.returncode}); last "
                                         f"{name!r}: {seen[-1:]}\n{self.proc.stderr[-3000:]}")
                continue
            if time.monotonic() > deadline:
                raise AssertionError(f"waiting for {what}: not within {timeout} s; last "
                                     f"{name!r} of {len(seen)}: {seen[-1:]}")
            time.sleep(0.2)
