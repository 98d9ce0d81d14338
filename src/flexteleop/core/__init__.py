"""Contracts shared by every system: Protocols, the registry, results, progress. No physics."""
