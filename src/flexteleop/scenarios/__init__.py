"""Scenario files shipped with flexteleop (TOML; see flexteleop.onedof.scenario)."""
