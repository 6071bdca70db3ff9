"""Digitize: a leaf scan becomes a leaf model (OpenCV)."""
