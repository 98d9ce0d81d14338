"""Analyses of the CTR teleoperator: steady states, transmitted stiffness, palpation."""
