"""Calibrating simulated participants on people: targets, cheap simulations, the fit, the profile it writes."""
