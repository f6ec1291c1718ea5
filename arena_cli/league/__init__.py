"""A persistent league: entrants, matches and ratings kept in a database (arena league)."""
