"""force_control."""
