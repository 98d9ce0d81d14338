"""The fixed-rate loop: simulated clock or wall clock, and the devices it talks to."""
