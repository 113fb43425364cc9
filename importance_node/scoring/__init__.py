"""Counterfactual scoring: removal, perturbations, combination."""
