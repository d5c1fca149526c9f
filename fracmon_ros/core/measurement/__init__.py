"""Measuring a frequency response: excitation signals (multisine, stepped sine, chirp) and FRF
estimation."""
