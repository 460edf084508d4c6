"""The furnishing rules, one function per room type (``rule(canvas, rng, style)``), grouped by kind of room;
``procedural.furnish`` picks the rule of a room."""
