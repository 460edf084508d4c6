"""Room layouts from heatmaps (``room_layout``), placing blind nodes (``compose``), proposing them
(``proposals``), search plans inside a room (``plans``), and the presence claims (``presence``; their
calibration maps ``calibration``, the labeller's completeness ``completeness``)."""
