"""Fractional calculus: Grünwald–Letnikov derivatives, Padé approximants of s^q, the chapter-3
time-domain models."""
