"""Devices the runtime loop talks to (master devices over the network)."""
