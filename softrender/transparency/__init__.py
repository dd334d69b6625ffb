"""Transparency: the methods (their registry and facts), and the BSP trees that order triangles back to front."""
