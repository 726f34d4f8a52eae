"""Planar quadrotor of Shen and Tsuchiya: plant, offline closed loop and simulator node."""
