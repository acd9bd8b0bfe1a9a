"""/v1/jobs: the HTTP resource over the job engine (routes, schemas and the logic behind them)."""
