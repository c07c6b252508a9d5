"""Thin Gymnasium environments over the physics layers."""
