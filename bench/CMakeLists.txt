# Benchmark programs (not tests): each prints medians of repeated runs. See README "Performance".
