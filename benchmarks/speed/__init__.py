"""Speed benchmarks: seconds, CPU time and memory of the stages and commands (README.md lists them)."""
