"""Concentric tube mechanics: the closed-form torsion-free pair and the N-tube torsional model."""
