"""Which publisher an input follows (:mod:`fracmon_ros.core.online.sources`), offline."""

from __future__ import annotations

from fracmon_ros.core.online.sources import SourceSelector, sources_report

REAL, INTRUDER, RESTARTED = b"\x01" * 16, b"\x02" * 16, b"\x03" * 16


def test_first_publisher_followed_others_counted() -> None:
    sel = SourceSelector("/ns/response")
    sel.publishers_seen([(REAL, "/ns/network_sim"), (INTRUDER, "/ns/intruder")])
    assert sel.accept(REAL) and sel.followed_node == "/ns/network_sim"
    assert [sel.accept(INTRUDER) for _ in range(3)] == [False] * 3
    assert sel.accept(REAL)
    assert sel.ignored == {"/ns/intruder": 3}
    warn, text, values = sources_report([sel])
    assert warn and "/ns/intruder" in text and "following /ns/network_sim" in text
    assert values == {"/ns/response: publishers": 2, "/ns/response: source": "/ns/network_sim",
                      "/ns/response: ignored_messages": 3}


def test_named_source_wins_even_when_it_speaks_second() -> None:
    sel = SourceSelector("/ns/response", source="/ns/network_sim")
    sel.publishers_seen([(REAL, "/ns/network_sim"), (INTRUDER, "/ns/intruder")])
    assert not sel.accept(INTRUDER)
    assert sel.accept(REAL) and not sel.accept(INTRUDER)
    assert sel.followed == REAL and sum(sel.ignored.values()) == 2


def test_restarted_source_followed_by_name_intruder_not() -> None:
    sel = SourceSelector("/ns/response")
    sel.publishers_seen([(REAL, "/ns/network_sim")])
    assert sel.accept(REAL)
    # the producer restarts (new GID, same node name); an intruder appears meanwhile
    sel.publishers_seen([(RESTARTED, "/ns/network_sim"), (INTRUDER, "/ns/intruder")])
    assert not sel.accept(INTRUDER)
    assert sel.accept(RESTARTED) and sel.source_changes == 1
    assert sources_report([sel])[2]["/ns/response: source_changes"] == 1


def test_one_publisher_is_ok_and_unknown_names_shown_by_gid() -> None:
    sel = SourceSelector("/ns/response")
    assert sel.accept(REAL)  # before any graph update: pinned by its GID
    sel.publishers_seen([(REAL, "/ns/network_sim")])
    assert sel.followed_node == "/ns/network_sim"
    assert sources_report([sel])[0] is False
    sel.publishers_seen([(REAL, "/ns/network_sim"), (INTRUDER, "")])
    assert sel.others() == [f"gid {INTRUDER.hex()}"]


def test_restart_while_the_killed_publisher_is_still_listed() -> None:
    """SIGKILL: the graph lists the dead GID until its lease expires; the new GID of the same
    node is followed at once, and the old one never again."""
    sel = SourceSelector("/ns/response")
    sel.publishers_seen([(REAL, "/ns/network_sim")])
    assert sel.accept(REAL)
    sel.publishers_seen([(REAL, "/ns/network_sim"), (RESTARTED, "/ns/network_sim")])
    assert sel.accept(RESTARTED) and sel.source_changes == 1
    assert not sel.accept(REAL)  # a second live node of that name: counted, not followed
    assert sel.accept(RESTARTED) and sel.source_changes == 1


def test_silent_ghosts_of_a_killed_process_are_counted_not_warned() -> None:
    """A host killed and started again: its new identifier's graph still lists the old
    simulator's publisher (nameless, or under the same node name) until its lease expires.
    Silent, it is counted, not warned about; once it sends, or a publisher of another node
    is listed, the input warns."""
    sel = SourceSelector("/ns/response")
    sel.publishers_seen([(RESTARTED, "/ns/network_sim"), (REAL, "/ns/network_sim")])
    assert sel.accept(RESTARTED)
    assert sources_report([sel])[0] is False
    sel.publishers_seen([(RESTARTED, "/ns/network_sim"), (REAL, "")])
    warn, _, values = sources_report([sel])
    assert not warn and values["/ns/response: publishers"] == 2
    assert not sel.accept(REAL)  # the nameless one speaks: ignored, and now a warning
    warn, text, _ = sources_report([sel])
    assert warn and "1 messages" in text
    other = SourceSelector("/ns/response")
    other.publishers_seen([(REAL, "/ns/network_sim"), (INTRUDER, "/ns/intruder")])
    assert other.accept(REAL)
    assert other.rivals() == ["/ns/intruder"] and sources_report([other])[0] is True
