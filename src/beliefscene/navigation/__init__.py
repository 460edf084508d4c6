"""Navigation in a building: room connectivity (doors, stairs, passages), travel distances and search plans."""
