"""Independent implementations used only as test oracles (no code shared with fast paths)."""
