"""Per-axis controllers, gain sets, linear analysis and gain tuning."""
