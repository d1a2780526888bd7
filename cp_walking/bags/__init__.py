"""MCAP recording, replay and reporting."""
