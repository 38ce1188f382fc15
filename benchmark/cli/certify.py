"""``bearing certify``: Lemma 2 / Theorem 1 for a scenario's initial state."""

from __future__ import annotations

import math

from bearing_env.paper import PAPER_GAINS

from .common import NONNEGATIVE, POSITIVE, SEED, command

GAINS = ("k_p", "adaptation_gain", "beta", "gamma")


def add(sub) -> None:
    c = command(
        sub,
        "certify",
        "Lemma 2 / Theorem 1 certificate of a scenario's initial state",
        "bearing certify --scenario paper_case1 --mu 0.93",
        run,
    )
    c.add_argument("--scenario", default="paper_case1", help="a registered scenario or a .json/.toml scenario file")
    c.add_argument("--mu", type=POSITIVE, default=0.93, help="the level mu of the sublevel set Omega_c, in (0, 2]")
    c.add_argument("--seed", type=SEED, default=0, help="seed of the initial state where it is random")
    c.add_argument(
        "--k-p",
        type=NONNEGATIVE,
        default=None,
        help=f"bearing gain k_p (default: the file's, else the paper's {PAPER_GAINS.k_p:g})",
    )
    c.add_argument(
        "--adaptation-gain",
        type=NONNEGATIVE,
        default=None,
        help=f"Lambda = this times I (default: the file's, else the paper's {PAPER_GAINS.adaptation_gain:g})",
    )
    c.add_argument(
        "--beta",
        type=NONNEGATIVE,
        default=None,
        help=f"beta (default: the file's, else the paper's {PAPER_GAINS.beta:g})",
    )
    c.add_argument(
        "--gamma",
        type=NONNEGATIVE,
        default=None,
        help="gamma (default: 1 if the leaders accelerate, else 0, as the paper)",
    )
    c.add_argument("--json", help="also write the certificate as JSON to this file")


def run(args) -> int:
    from bearing_env.certify import certified_fraction, certify
    from bearing_env.io import write_json
    from bearing_env.registry import load_scenario

    scenario, file_gains = load_scenario(args.scenario)
    gains = (file_gains or PAPER_GAINS).replace(**{k: getattr(args, k) for k in GAINS if getattr(args, k) is not None})
    c = certify(scenario, args.mu, seed=args.seed, gains=gains)
    frac = certified_fraction(scenario, gains=gains)
    print(f"Certificate for {scenario.name} at mu = {args.mu} (seed {args.seed}); gains {gains}\n")
    print(c.table())
    print(
        f"\nV(0) = {c.V0:.5f}  (bearing {c.V0_bearing:.5f}, velocity {c.V0_velocity:.5f}, "
        f"eta {c.V0_eta:.5f}, parameter {c.V0_parameter:.5f});  delta_a = {c.delta_a:.5f}"
    )
    print(
        f"Theorem 1 {'holds' if c.holds else 'does NOT hold (the rows marked NO)'} at mu = {args.mu:g} for "
        "this initial state and these gains."
    )
    print(
        f"Certified share of the start distribution, each start at the best mu below mu_bar = {frac.mu_bar:.4f} "
        f"({frac.starts} draws{'' if frac.distinct else '; starts are fixed'}): {frac.fraction:.1%}"
    )
    if not c.holds and args.mu >= frac.mu_bar:
        hint = math.floor(0.95 * frac.mu_bar * 100) / 100
        print(
            f"mu = {args.mu:g} is not below this formation's mu_bar = {frac.mu_bar:.4f}, which Lemma 2 needs; a mu "
            f"below it, e.g. --mu {hint:g}, certifies what it can"
        )
    if args.json:
        write_json(args.json, c.as_dict() | {"certified_fraction": frac.fraction, "certified_starts": frac.starts})
    return 0
