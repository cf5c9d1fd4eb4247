"""Monte Carlo campaigns: scenarios x controllers x seeds x a parameter grid, run as independent
tasks on an executor (a local process pool, or ray), streamed into a resumable Parquet table."""
