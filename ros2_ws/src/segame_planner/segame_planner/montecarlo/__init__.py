"""Monte Carlo study of the paper (Table I ranges): scenarios, trials, executors, summary."""
