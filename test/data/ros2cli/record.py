"""Record the real ``ros2`` command-line tools' answers on the graph of
``test/helpers/cli_graph.py``, one ``<case>.txt`` per command (exit status, stdout, stderr).

    ROS_DOMAIN_ID=<free id> ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \\
      .venv/bin/python test/data/ros2cli/record.py /path/to/scratch/bin/ros2

``ros2`` is ros2cli built in a scratch venv, never in the project's (see README.md here). The
daemon is started first (as a user's first ``ros2`` command does) and stopped at the end.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "helpers"))

from cli_graph import CASES, node_commands, render  # noqa: E402


def main() -> int:
    ros2 = sys.argv[1]
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        prefix = Path(os.environ.get("AMENT_PREFIX_PATH", sys.prefix).split(":")[0])
        procs = [subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                 for argv in node_commands(bag).values()]
        try:
            subprocess.run([ros2, "daemon", "start"], check=False)
            time.sleep(30.0)  # the nodes are up and discovered
            for name, args in CASES.items():
                done = subprocess.run([ros2, *args], capture_output=True, text=True,
                                      timeout=120)
                (HERE / f"{name}.txt").write_text(render(done.returncode, done.stdout,
                                                         done.stderr, bag, prefix),
                                                  encoding="utf-8")
                print(name, done.returncode)
        finally:
            for proc in procs:
                proc.send_signal(2)
            for proc in procs:
                proc.wait(30)
            subprocess.run([ros2, "daemon", "stop"], check=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
