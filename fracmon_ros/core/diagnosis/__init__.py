"""Diagnosis: healthy baseline, damage detection and classification, localisation, detection-rate
studies."""
