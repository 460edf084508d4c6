"""Placing blind nodes (``placement``), proposing them, and search plans inside a room (``plans``)."""
