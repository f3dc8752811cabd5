"""Moves -> path pieces -> speed limits -> speed plan -> sampled rows."""
