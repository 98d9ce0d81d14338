"""Mechanics shared by the teleoperated systems: the Cosserat rod and tube kinematics."""
