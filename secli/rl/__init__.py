"""Reinforcement-learning learners shared by the baselines and the hierarchical agent."""
