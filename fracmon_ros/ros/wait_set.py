"""One wait set kept between an executor's rounds, rebuilt only when its entities change.

rclpy's ``Executor._wait_for_ready_callbacks`` builds the wait set again at every wait, in
Python: for each subscription, timer, client and service of every node it checks the callback
group, enters the handle in an ``ExitStack``, adds it to a new ``rcl_wait_set``, and after the
wait searches the ready lists once per entity.  A formation host of 50 formations has ~1500
entities (70 % of them the nodes' parameter services, idle nearly always), so each wait cost it
~20 ms of GIL, 16 % of the host's samples in py-spy (``benchmarks/bench_host_wait.py``).

A :class:`KeptWaitSet` keeps the entity lists, one ``_rclpy.WaitSet`` of their size and a table
from each handle's pointer to its entity; a round re-adds the handles (``rcl_wait`` clears the
entries that were not ready, so they are added every time), waits, and looks up only the ready
ones.  Its :attr:`~KeptWaitSet.key` — every node's entity lists by identity — is compared at
each round, so an entity created or destroyed (which also wakes the executor) rebuilds it.
Each handle is entered (its use count: rclpy destroys a handle in use only when it is released)
for the wait, as rclpy's ``ExitStack`` does.

What it covers: nodes with subscriptions, timers, clients, services and waitables (QoS event
handlers: each is asked whether it is ready, once per round, not searched for in the list of all
of them as rclpy does).  Nodes with guard conditions are :func:`supported` ``False``: the
executor then waits rclpy's way.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.waitable import NumberOfEntities

__all__ = ["KINDS", "KeptWaitSet", "key_of", "supported"]

KINDS = ("timer", "subscription", "client", "service")
"""The entity kinds a :class:`KeptWaitSet` waits on, in the order rclpy yields a node's ready
callbacks (its guard conditions, which come between, are not covered)."""

_LISTS = {"timer": "timers", "subscription": "subscriptions", "client": "clients",
          "service": "services"}


def key_of(nodes: Sequence[Any]) -> tuple:
    """The nodes and each one's entity lists (then its waitables and guard conditions), by
    identity: equal keys, the same wait set."""
    return tuple((node, *(tuple(getattr(node, _LISTS[k])) for k in KINDS),
                  tuple(node.waitables), tuple(node.guards)) for node in nodes)


def supported(key: tuple) -> bool:
    """Whether none of the nodes of ``key`` (:func:`key_of`) has a guard condition (module
    docstring)."""
    return not any(guards for *_, guards in key)


class KeptWaitSet:
    """The wait set of ``key`` (:func:`key_of`) and ``guards`` (the executor's own guard
    conditions), to be used while :attr:`key` stays the nodes' key."""

    def __init__(self, key: tuple, guards: Sequence[Any], context: Any) -> None:
        self.key = key
        self.guards = [gc for gc in guards if gc is not None]
        self._entries: dict[str, list[tuple[tuple[int, int], Any, Any]]] = {k: [] for k in KINDS}
        """Per kind: (order, entity, node); order is the rclpy order of yielding: every node's
        waitables first (0, i), then node by node its timers, subscriptions, … (1, i)."""
        self._waitables: list[tuple[tuple[int, int], Any, Any]] = []
        order = 0
        for node, *lists, waitables, _guards in key:
            for waitable in waitables:
                self._waitables.append(((0, order), waitable, node))
                order += 1
            for kind, entities in zip(KINDS, lists, strict=True):
                for entity in entities:
                    self._entries[kind].append(((1, order), entity, node))
                    order += 1
        self._by_pointer = {k: {e.handle.pointer: (o, e, n) for o, e, n in entries}
                            for k, entries in self._entries.items()}
        self._context = context
        size = NumberOfEntities(len(self._entries["subscription"]), len(self.guards),
                                len(self._entries["timer"]), len(self._entries["client"]),
                                len(self._entries["service"]))
        for _, waitable, _ in self._waitables:
            size += waitable.get_num_entities()
        ws = self._wait_set = _rclpy.WaitSet(
            size.num_subscriptions, size.num_guard_conditions, size.num_timers,
            size.num_clients, size.num_services, size.num_events, context.handle)
        add = {"timer": ws.add_timer, "subscription": ws.add_subscription,
               "client": ws.add_client, "service": ws.add_service}
        self._adders = [(add[k], e.handle) for k in KINDS for _, e, _ in self._entries[k]] + \
            [(ws.add_guard_condition, gc.handle) for gc in self.guards]
        """(add, handle) per entity and guard condition, in the order they are added."""
        self._handles = [handle for _, handle in self._adders] + \
            [w for _, w, _ in self._waitables]
        """What each wait enters (marks in use) first."""

    @contextmanager
    def _entered(self) -> Iterator[None]:
        entered = []
        try:
            for handle in self._handles:
                handle.__enter__()
                entered.append(handle)
            with self._context.handle:
                yield
        finally:
            for handle in reversed(entered):
                handle.__exit__(None, None, None)

    def wait(self, timeout_nsec: int) -> list[tuple[str, Any, Any]]:
        """Wait at most ``timeout_nsec`` (-1: forever) for an entity or a guard; the ready
        entities as (kind, entity, node), kind ``"waitable"`` or one of :data:`KINDS`, in
        rclpy's order.  InvalidHandle: an entity was destroyed (build a new one)."""
        with self._entered():
            ws = self._wait_set
            ws.clear_entities()
            for add, handle in self._adders:
                add(handle)
            for _, waitable, _ in self._waitables:
                waitable.add_to_wait_set(ws)
            ws.wait(timeout_nsec)
            ready = [(order, "waitable", w, node) for order, w, node in self._waitables
                     if w.is_ready(ws)]
            for kind in KINDS:
                table = self._by_pointer[kind]
                for pointer in ws.get_ready_entities(kind):
                    hit = table.get(pointer)  # None: a waitable's own (it said so above)
                    if hit is not None:
                        ready.append((hit[0], kind, hit[1], hit[2]))
        ready.sort(key=lambda item: item[0])
        return [(kind, entity, node) for _, kind, entity, node in ready]

