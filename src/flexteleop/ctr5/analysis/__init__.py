"""Analyses of the ctr5 teleoperator (stability of the sampled 3-D loop)."""
