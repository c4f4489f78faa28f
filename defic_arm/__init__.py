"""defic_arm."""
