"""Mask layout: a SensorDesign drawn as GDSII, its design-rule check and its check against the model."""
