"""The benchmark: entries → jobs → evaluate → aggregate → report, wired by :mod:`benchmark.leaderboard`
(docs/architecture.md); ``benchmark.tune`` chooses analytic entries' gains on the train split;
``benchmark.cli`` is the ``bearing`` command."""
