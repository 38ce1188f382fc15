"""Studies behind the benchmark's design choices, not part of the shipped package: each is a
``python -m studies.NAME --out docs/...`` run with a make target of its own (``make reproduce``,
``make conditioning``, ``make heldout``, ``make design``, ``make rl-report``)."""
