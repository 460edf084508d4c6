"""Placing blind nodes (``placement``), proposing them, search plans inside a room (``plans``), and the
presence claims: their calibration maps (``calibration``), rooms of known type (``completeness``)."""
