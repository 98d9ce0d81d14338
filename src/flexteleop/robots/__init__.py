"""Robot description files shipped with flexteleop (TOML; see ``docs/tubes.md``).

Load one by name with ``TubeRobot.from_toml("fig5")``.
"""
