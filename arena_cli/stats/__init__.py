"""Statistics: intervals for success rates, Bradley-Terry ratings, the sequential test."""
