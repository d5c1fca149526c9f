"""The identifier's logic on streams of blocks (the one code path for node, tests and replay)."""
