"""The science sub-commands, offline: ``fracmon identify``/``bode`` (from CSV or a bag),
``localize``, ``roc``, ``walker-study`` and ``paper``."""
