"""The demonstrations: ``fracmon demo`` (one formation, many, or the walker; the node processes it
starts) and ``fracmon fleet`` (the fleet view of a running or recorded demo)."""
