"""MuJoCo simulation of the biped: model, physics wrapper and the sim bridge node."""
