"""The emulated six-axis joint simulator (modelled on the AMTI VIVO)."""
