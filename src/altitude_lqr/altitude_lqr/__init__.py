"""Altitude LQR without feed-forward (Eqs. 12-14) and attitude/position PD laws (Eqs. 15-16)."""
