"""Driving a path: Ackermann (bicycle) model and pure-pursuit controller."""
