"""The RL hyperparameter search (agents.search): trial 0 is the command's recipe, every trial is one
training run scored on the validation seeds, and the record states the budget it spent."""

import pytest

pytest.importorskip("torch")
pytest.importorskip("optuna")


def test_the_search_starts_from_the_recipe_and_states_its_budget(tmp_path):
    from agents.search import SPACE, search
    from agents.train import resolve_options
    from bearing_env.io import load_json

    options = resolve_options(n_steps=64, n_epochs=4, gamma_horizon=2.0, num_worlds=1, timesteps=300, eval_every=300)
    record = search(2, tmp_path, seed=3, scenarios=["case2_train"], progress=False, **options)
    assert record == load_json(tmp_path / "search.json")
    first, second = record["trials"]
    assert first["options"] == {
        "learning_rate": 3e-4,
        "n_epochs": 4,
        "gamma_horizon": 2.0,
        "log_std_init": -1.0,
        "n_steps": 64,
    }
    assert second["options"] != first["options"] and set(second["options"]) == set(SPACE)
    for t in record["trials"]:
        config = load_json(next((tmp_path / f"trial_{t['trial']}").glob("*/seed_3/best.json")))
        assert config["seed"] == 3 and config["hyperparameters"]["n_epochs"] == t["options"]["n_epochs"]
        assert t["env_steps"] >= 300 and t["episodes"] > 0 and t["cpu_time_s"] > 0
    budget = record["budget"]
    assert budget["trials"] == 2 and budget["env_steps"] == first["env_steps"] + second["env_steps"]
    assert record["best"]["objective"] == min(first["objective"], second["objective"])
    assert "timesteps" in record["fixed"] and "n_epochs" not in record["fixed"]


def test_a_recipe_outside_the_space_is_refused_before_any_training(tmp_path):
    from agents.search import search

    with pytest.raises(ValueError, match="n_steps=16 .* outside the search space"):
        search(1, tmp_path, scenarios=["case2_train"], n_steps=16, timesteps=100)
    with pytest.raises(ValueError, match="trials must be an integer"):
        search(0, tmp_path, scenarios=["case2_train"], timesteps=100)
    assert not any(tmp_path.iterdir())
