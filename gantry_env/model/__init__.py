"""The robot model: every name and number, the MJCF builder, where the generated XML lives."""
