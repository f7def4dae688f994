"""``model: auto``: train a model on a batch-simulated study on first use, and cache it.

The cache key is the software version and the parts of the config that shape the features (the
screen and the game layout), so a changed layout trains a new model instead of reusing a wrong one.
"""

from __future__ import annotations

import hashlib
import json
import logging
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from runtime import __version__
from runtime.config import SessionConfig
from runtime.schema import to_plain

log = logging.getLogger(__name__)

AUTO_PARTICIPANTS = 8
AUTO_TRIALS = 2
AUTO_SEED = 20190


def cache_key(config: SessionConfig) -> str:
    from predictor.persist import FORMAT_VERSION  # a model of another format is trained anew

    shape = {
        "version": __version__,
        "format": str(FORMAT_VERSION),
        "screen": to_plain(config.screen),
        "game": to_plain(config.game),
    }
    if config.roles.predictor is not None and config.roles.predictor.scorer != "svm":
        shape["scorer"] = config.roles.predictor.scorer
    shape["game"].pop("show_prediction", None)
    shape["game"].pop("display", None)
    shape["game"].pop("screenshot", None)
    return hashlib.sha256(json.dumps(shape, sort_keys=True).encode()).hexdigest()[:16]


def resolve_auto_model(config: SessionConfig) -> SessionConfig:
    """The config with ``roles.predictor.model: auto`` replaced by a trained, cached model's path."""
    role = config.roles.predictor
    if role is None or role.model != "auto":
        return config
    model_dir = (Path(role.cache_dir) / "models" / f"auto-{cache_key(config)}").resolve()
    if not (model_dir / "manifest.json").exists():
        print(
            f"predictor: model auto: training one on a simulated study ({AUTO_PARTICIPANTS} participants × "
            f"{AUTO_TRIALS} trials), cached in {model_dir} (once; about a minute)",
            file=sys.stderr,
            flush=True,
        )
        train_auto_model(config, model_dir)
    else:
        print(f"predictor: model auto: using the cached model in {model_dir}", file=sys.stderr, flush=True)
    roles = replace(config.roles, predictor=replace(role, model=str(model_dir)))
    return replace(config, roles=roles)


def train_auto_model(config: SessionConfig, model_dir: Path) -> None:
    from blockcopy.simulate.command import simulate_main
    from blockcopy.simulate.plan import without_assistance
    from predictor.cli import train_main

    with tempfile.TemporaryDirectory() as tmp:
        config_file = Path(tmp) / "config.yaml"
        study = without_assistance(config)  # a study without live roles: no predictor, no assistance
        config_file.write_text(study.to_yaml())
        status = simulate_main(
            participants=AUTO_PARTICIPANTS,
            trials=AUTO_TRIALS,
            seed=AUTO_SEED,
            out=Path(tmp) / "sim",
            config=config_file,
            practice=False,
            workers=None,
        )
        if status != 0:
            raise RuntimeError(f"simulating the training study failed ({status})")
        role = config.roles.predictor
        scorer = "svm" if role is None else role.scorer
        if train_main([Path(tmp) / "sim"], model_dir, models=(scorer,)) != 0:
            raise RuntimeError(f"training the auto model into {model_dir} failed")
