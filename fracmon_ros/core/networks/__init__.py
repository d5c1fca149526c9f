"""Mechanical networks: admittance algebra, damage specifications, general networks, the tree and
ladder formations, large-network limits."""
