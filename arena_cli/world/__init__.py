"""The world of a match: the arena and its map files, the tactical goal, lidar sensing."""
