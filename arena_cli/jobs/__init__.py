"""Jobs played chunk by chunk into a folder: run, tournament, duel, check, and their files."""
