"""What every layer shares: codes, limits, errors, seeds, safe reads and writes, consoles."""
