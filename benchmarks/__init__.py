"""Throughput, latency, gradient-cost and Monte-Carlo benchmarks: python -m benchmarks [--quick]."""
