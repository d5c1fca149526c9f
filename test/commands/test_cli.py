"""The ``fracmon`` entry point: every listed sub-command is registered by its module."""

import argparse

import pytest

from fracmon_ros.cli import COMMANDS, build_parser


def _registered(parser: argparse.ArgumentParser) -> set[str]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return set(action.choices)


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_each_command_module_registers_its_name(name):
    assert name in _registered(build_parser(name))


def test_full_parser_has_every_command():
    assert _registered(build_parser()) == set(COMMANDS)
