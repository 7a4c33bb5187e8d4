# The paper's wiping experiment (§3.2, Fig. 4), as a study of one run so that
# benchmarks/results.py can regenerate its table in docs/results.md like the others.
base: ../wiping.yaml
