"""Analysis of swarm runs and optimizers: reports, figures, the demo, the Table 1/6 campaigns, benchmarks."""
