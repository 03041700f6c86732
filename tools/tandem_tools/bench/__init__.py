"""The benchmarks behind BENCHMARKS.md, one module per subject (./tandem bench
runs them all): each measures its comparison side by side in one run,
interleaved, the median of several repeats, and gives its figures and the
table they go into."""
