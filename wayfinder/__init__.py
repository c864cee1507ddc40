"""Wayfinder: a wearable navigation aid for blind and visually impaired pedestrians."""
