"""Learning: DQN training (the paper's Models 1-3) and the standard environments."""
