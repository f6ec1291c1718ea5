"""Matches: the policy protocol, calls into policies, the lockstep match engine, the registry."""
