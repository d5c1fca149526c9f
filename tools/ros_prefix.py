"""Make the venv a ROS 2 install prefix, laid out like a colcon install space.

Run by ``make venv`` with the venv's Python after ``pip install -e .``::

    .venv/bin/python tools/ros_prefix.py

What ``ros2 run``, ``ros2 launch`` (launch_ros), ``ros2 pkg`` and ``ros2 interface`` look for,
relative to the prefix ``sys.prefix``:

- ``lib/fracmon_ros/<node>``: every node executable (links to the console scripts pip wrote into
  ``bin/``; the node list is the installed ``fracmon_ros.nodes.*`` entry points);
- ``share/fracmon_ros/{package.xml,config/*.yaml,launch/*.launch.xml}`` and the ament index
  marker ``share/ament_index/resource_index/packages/fracmon_ros`` (links to the repository's
  files, like ``colcon build --symlink-install``: an editable install skips setup.py's
  ``data_files``);
- ``local_setup.sh``/``setup.sh`` (and ``.bash``/``.zsh`` wrappers) that put the prefix on
  ``AMENT_PREFIX_PATH``, ``CMAKE_PREFIX_PATH`` and ``PATH``, for a ROS user to source, and the
  same lines in ``bin/activate`` (undone by ``deactivate``).

Idempotent: re-running replaces what it wrote before.  ``fracmon`` itself needs none of it.
"""

from __future__ import annotations

import os
import sys
from importlib.metadata import distribution
from pathlib import Path

PACKAGE = "fracmon_ros"
REPO = Path(__file__).resolve().parent.parent
PREFIX = Path(sys.prefix)

SHARE_LINKS = {
    f"share/ament_index/resource_index/packages/{PACKAGE}": f"resource/{PACKAGE}",
    f"share/{PACKAGE}/package.xml": "package.xml",
}
"""Install-prefix path → repository file it links to."""

SHARE_DIRS = {f"share/{PACKAGE}/config": "config/*.yaml",
              f"share/{PACKAGE}/launch": "launch/*.launch.xml"}
"""Install-prefix directory → repository files linked into it one by one (``ros2 launch``
searches the share directory with ``os.walk``, which does not enter a linked directory)."""

PATH_VARIABLES = (("AMENT_PREFIX_PATH", ""), ("CMAKE_PREFIX_PATH", ""), ("PATH", "/bin"))
"""Variables the setup files prepend the prefix (plus the suffix) to."""

ACTIVATE_BEGIN = "# >>> fracmon_ros: the venv is a ROS 2 install prefix >>>"
ACTIVATE_END = "# <<< fracmon_ros <<<"
DEACTIVATE_LINE = '    _fracmon_ros_deactivate 2> /dev/null || true  # fracmon_ros'


def node_executables() -> dict[str, Path]:
    """Node name → the console script pip installed for it (``fracmon_ros.nodes.<node>``)."""
    scripts = PREFIX / "bin"
    return {ep.name: scripts / ep.name
            for ep in distribution(PACKAGE).entry_points
            if ep.group == "console_scripts" and ep.value.startswith(f"{PACKAGE}.nodes.")}


def _link(path: Path, target: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.is_symlink() or path.is_file():
        path.unlink()
    path.symlink_to(target)


def link_executables() -> list[str]:
    """``lib/fracmon_ros/<node>`` for every node; returns the node names."""
    libexec = PREFIX / "lib" / PACKAGE
    nodes = node_executables()
    for stale in libexec.glob("*") if libexec.is_dir() else ():
        if stale.is_symlink() and stale.name not in nodes:
            stale.unlink()
    for name, script in sorted(nodes.items()):
        if not os.access(script, os.X_OK):
            raise SystemExit(f"error: {script} is not an executable: is {PACKAGE} installed "
                             "into this venv?")
        _link(libexec / name, Path(os.path.relpath(script, libexec)))
    return sorted(nodes)


def link_share() -> None:
    """The package's share directory and ament index marker, linked into the repository."""
    for dest, source in SHARE_LINKS.items():
        _link(PREFIX / dest, REPO / source)
    for dest, pattern in SHARE_DIRS.items():
        directory = PREFIX / dest
        if directory.is_symlink():  # a linked directory, as an earlier layout had
            directory.unlink()
        directory.mkdir(parents=True, exist_ok=True)
        sources = {path.name: path for path in sorted(REPO.glob(pattern))}
        for stale in directory.iterdir():
            if stale.is_symlink() and stale.name not in sources:
                stale.unlink()
        for name, source in sources.items():
            _link(directory / name, source)


def environment_lines() -> list[str]:
    """POSIX sh lines that prepend the prefix to each of :data:`PATH_VARIABLES` once."""
    lines = [f'_fracmon_ros_prefix="{PREFIX}"']
    for name, suffix in PATH_VARIABLES:
        value = f"$_fracmon_ros_prefix{suffix}"
        lines += [
            f'case ":${{{name}:-}}:" in',
            f'  *":{value}:"*) ;;',
            f'  *) {name}="{value}${{{name}:+:${name}}}" ;;',
            "esac",
            f"export {name}",
        ]
    lines.append("unset _fracmon_ros_prefix")
    return lines


def write_setup_files() -> None:
    """``local_setup.sh`` (this prefix alone) and ``setup.sh`` (the same: the prefix chains no
    other workspace; its ROS packages are in it), plus bash/zsh wrappers like colcon's."""
    body = "\n".join([
        f"# Generated by tools/ros_prefix.py: the {PACKAGE} venv as a ROS 2 install prefix.",
        "# Source it (. ./local_setup.sh); running it changes nothing.",
        *environment_lines(),
    ]) + "\n"
    for name in ("local_setup.sh", "setup.sh"):
        (PREFIX / name).write_text(body, encoding="utf-8")
    for shell in ("bash", "zsh"):
        for name in ("local_setup", "setup"):
            (PREFIX / f"{name}.{shell}").write_text(
                f'# Generated by tools/ros_prefix.py\n. "{PREFIX}/{name}.sh"\n', encoding="utf-8")


def patch_activate() -> None:
    """Append the environment to ``bin/activate`` and undo it in ``deactivate``."""
    activate = PREFIX / "bin" / "activate"
    text = activate.read_text(encoding="utf-8")
    if ACTIVATE_BEGIN in text:
        text = text[:text.index(ACTIVATE_BEGIN)].rstrip("\n") + "\n"
    if DEACTIVATE_LINE not in text:
        opening = "deactivate () {\n"
        if opening not in text:
            raise SystemExit(f"error: no 'deactivate () {{' in {activate}")
        text = text.replace(opening, opening + DEACTIVATE_LINE + "\n", 1)
    saved = [f'_fracmon_ros_old_{name}="${{{name}-}}"' for name, _ in PATH_VARIABLES
             if name != "PATH"]
    restore = []
    for name, _ in PATH_VARIABLES:
        if name == "PATH":  # the venv's own deactivate restores PATH
            continue
        restore += [f'    if [ -n "$_fracmon_ros_old_{name}" ]; then '
                    f'export {name}="$_fracmon_ros_old_{name}"; else unset {name}; fi',
                    f"    unset _fracmon_ros_old_{name}"]
    block = [
        ACTIVATE_BEGIN,
        *saved,
        "_fracmon_ros_deactivate () {",
        *restore,
        "    unset -f _fracmon_ros_deactivate",
        "}",
        *environment_lines(),
        ACTIVATE_END,
    ]
    activate.write_text(text + "\n".join(block) + "\n", encoding="utf-8")


def main() -> int:
    nodes = link_executables()
    link_share()
    write_setup_files()
    patch_activate()
    print(f"ROS prefix {PREFIX}: lib/{PACKAGE}/{{{','.join(nodes)}}}, share/{PACKAGE}, "
          "setup.sh, bin/activate")
    return 0


if __name__ == "__main__":
    sys.exit(main())
