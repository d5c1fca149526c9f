"""Which topics a recorder records or a player plays: an explicit list and an exclude regex."""

from __future__ import annotations

import re
from collections.abc import Iterable

from fracmon_ros.core.errors import ConfigurationError

__all__ = ["TopicFilter"]


class TopicFilter:
    """``only`` (absolute topic names; empty = every topic) minus topics matching ``exclude``
    (``re.search``; empty = none). An invalid regex is a ``ConfigurationError`` naming it."""

    def __init__(self, only: Iterable[str] = (), exclude: str = "") -> None:
        self.only = frozenset(t for t in only if t)
        try:
            self.exclude = re.compile(exclude) if exclude else None
        except re.error as exc:
            raise ConfigurationError(
                f"exclude = {exclude!r} is not a regular expression: {exc}") from None

    def __call__(self, topic: str) -> bool:
        """Whether ``topic`` is selected."""
        if self.only and topic not in self.only:
            return False
        return not (self.exclude is not None and self.exclude.search(topic))

    def missing(self, available: Iterable[str]) -> list[str]:
        """Topics asked for by name that are not in ``available``, sorted."""
        return sorted(self.only - set(available))
