"""Terrain: the world file (features, boxes, surface) and plans with footholds on it."""
