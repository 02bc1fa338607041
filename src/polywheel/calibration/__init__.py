"""Calibration from measured wheels: the frequency-domain transfer model, the measurement reader, the fit."""
