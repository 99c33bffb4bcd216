"""``hosmc export-c``: the command line of the C export (:func:`hosmc.export.export_c`).

::

    hosmc export-c NAME --out DIR [--set KEY=VALUE ...] [--from FILE.toml] [--plant [PLANT]]
                   [--estimator] [--real double|float] [--name CNAME] [--force]

``--set k3=40`` sets a controller parameter, ``--set plant.m=0.2`` a nominal plant parameter and
``--set estimator.kind=levant`` a field of the estimator stage (of every channel's, on a plant with several axes).
With a plant of several axes (``--plant two_link_arm``) the law runs on every channel, and a parameter may take
one value per channel
(``--set K=[30, 20]``, :func:`hosmc.vector_loop.per_channel`); an underactuated law
(:mod:`hosmc.controllers.underactuated`, e.g. on a cart-pole with ``m < n``) is one law on the whole state.
``--from`` reads the ``[controllers.NAME]``
table of a TOML file: a scenario (then its plant and ``[estimator]`` are the defaults of ``--plant`` and
``--estimator``; a scenario of a plant with several axes exports its laws as it builds them, one per channel,
with its plant's model, ``--plant`` implied) or an override file such as the ``best.toml`` that tuning writes.
Everything is validated before a file is written; existing exported files in ``DIR`` are replaced only with ``--force``.
"""

from __future__ import annotations

import argparse
import dataclasses
import tomllib
from pathlib import Path
from typing import Any

from ..controllers import ControllerParams, get_controller, make_controller
from ..controllers.underactuated import is_underactuated
from ..loop_rules import check_measurement
from ..outdir import claim
from ..plant import Plant
from ..realism import Estimator, Sensor
from ..validation import InputError
from ..vector_loop import per_channel
from ..vector_plant import VectorPlant
from .generate import export_c, generate_sources

__all__ = ["add_export_arguments", "export_command", "resolve"]


def add_export_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``hosmc export-c``."""
    p.add_argument("controller", help="registered controller name (hosmc list)")
    p.add_argument("--out", required=True, help="output directory (created)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="controller parameter (k3=40), nominal plant parameter (plant.m=0.2) or estimator "
                        "field (estimator.kind=levant)")  # fmt: skip
    p.add_argument("--from", dest="source", metavar="FILE", help="TOML file with a [controllers.NAME] table")
    p.add_argument("--plant", nargs="?", const="", default=None, metavar="PLANT",
                   help="compile the nominal model in (the --from scenario's plant or a registered plant; one with "
                        "several axes gives the law on every channel)")  # fmt: skip
    p.add_argument("--estimator", action="store_true",
                   help="compile the estimator stage in (output feedback; needs --plant)")  # fmt: skip
    p.add_argument("--real", choices=("double", "float"), default="double", help="default real type")
    p.add_argument("--name", default=None, help="C module name and prefix (default: the controller name)")
    p.add_argument("--force", action="store_true", help="replace earlier exported files in --out")


def _read_toml(path: str) -> dict[str, Any]:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except OSError as err:
        raise InputError(f"{path}: cannot read: {err.strerror}") from None
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"{path}: not valid TOML: {err}") from None
    except UnicodeDecodeError as err:  # a binary file: tomllib decodes before it parses
        raise InputError(f"{path}: not valid TOML: not UTF-8 text (byte {err.start})") from None


def resolve(
    args: argparse.Namespace,
) -> tuple[ControllerParams | tuple[ControllerParams, ...], Plant | VectorPlant | None, Estimator | None]:
    """The controller parameters (one law per channel for a plant with several axes), plant and estimator
    the arguments describe (validated)."""
    name = args.controller
    cls = get_controller(name)
    sets = dict(args.set)  # KEY=VALUE parsed by the command line (hosmc.cli.parse_set)
    ctrl_sets = {k: v for k, v in sets.items() if "." not in k}
    plant_sets = {k[6:]: v for k, v in sets.items() if k.startswith("plant.")}
    est_sets = {k[10:]: v for k, v in sets.items() if k.startswith("estimator.")}
    other = sorted(k for k in sets if "." in k and not k.startswith(("plant.", "estimator.")))
    if other:
        raise InputError(f"--set {other[0]}: keys are PARAM, plant.PARAM or estimator.FIELD")
    plant: Plant | None = None
    estimator = Estimator()
    table: dict[str, Any] = {}
    per: dict[str, Any] = {}  # one value per channel: laws of a plant with several axes
    plant_arg = args.plant
    if args.source is not None:
        doc = _read_toml(args.source)
        if "scenario" in doc or "base" in doc:
            from .. import scenario_io

            sc = scenario_io.load(args.source, overrides={f"controllers.{name}.{k}": v for k, v in ctrl_sets.items()})
            if name not in sc.controllers:
                raise InputError(f"{args.source}: scenario.controllers has no '{name}' ({', '.join(sc.controllers)})")
            # a plant with several axes: the scenario's laws, one per channel as it built them (their
            # per-channel values included); their module always holds the plant's model
            ctrl = sc.laws[name] if sc.is_vector else sc.controllers[name]
            ctrl_sets = {}
            plant, estimator = sc.plant, sc.estimator
            if sc.is_vector and plant_arg is None:
                plant_arg = ""
        else:
            tables = doc.get("controllers", {})
            if not isinstance(tables, dict) or not isinstance(tables.get(name, {}), dict):
                raise InputError(f"{args.source}: [controllers.{name}] must be a table")
            if name not in tables:
                raise InputError(f"{args.source}: has no [controllers.{name}] table (found: {', '.join(tables)})")
            table = dict(tables[name])
    if args.source is None or table:
        kw = {**table, **ctrl_sets}
        per = {k: v for k, v in kw.items() if isinstance(v, list)}
        try:
            ctrl = make_controller(name, **{k: v for k, v in kw.items() if k not in per})
        except TypeError as err:
            raise InputError(f"controller '{name}': {err}") from None
    if plant_arg is not None:
        if plant_arg != "" or plant is None:
            from ..registry import get_plant

            entry = get_plant(plant_arg or "inverted_pendulum")
            plant = entry.factory(entry.params_type(), entry.params_type())
        if plant_sets:
            valid = {f.name for f in dataclasses.fields(plant.nominal)}
            for k in plant_sets:
                if k not in valid:
                    raise InputError(f"--set plant.{k}: plant '{plant.name}' has {', '.join(sorted(valid))}")
            plant = plant.with_nominal(**plant_sets)
    elif plant_sets or args.estimator:
        raise InputError("--set plant.* and --estimator need --plant (the nominal model is compiled in)")
    else:
        plant = None
    if args.estimator:
        # a scenario of a plant with several axes gives one estimator per channel: --set changes every one
        ests = []
        for one in estimator if isinstance(estimator, tuple) else (estimator,):
            fields = {f.name: getattr(one, f.name) for f in dataclasses.fields(one)}
            for k in est_sets:
                if k not in fields:
                    raise InputError(f"--set estimator.{k}: the estimator has {', '.join(fields)}")
            ests.append(Estimator(**{**fields, **est_sets}))
        if all(e.kind == "none" for e in ests):
            raise InputError("--estimator: the estimator kind is 'none'; set estimator.kind=levant (or from --from)")
        estimator = ests[0] if len(ests) == 1 else tuple(ests)
    elif est_sets:
        raise InputError("--set estimator.* needs --estimator")
    if isinstance(plant, VectorPlant) and is_underactuated(cls):
        # one law on the whole state (hosmc.export.underactuated): its parameters are one number each
        if per:
            k = next(iter(per))
            raise InputError(f"--set {k}={per[k]}: {cls.LABEL} is one law on the whole state of plant "
                             f"'{plant.name}'; its parameters take one value")  # fmt: skip
    elif isinstance(plant, VectorPlant):
        # one law for every channel, with the values given per channel (a scenario may give the laws already)
        ctrl = per_channel(ctrl, plant.n, **per) if isinstance(ctrl, ControllerParams) else tuple(ctrl)
    elif per:
        k = next(iter(per))
        raise InputError(f"--set {k}={per[k]}: one value per channel needs a plant with several axes "
                         "(--plant two_link_arm)")  # fmt: skip
    else:
        assert isinstance(ctrl, cls)
    if args.estimator and not isinstance(plant, VectorPlant):
        # the loop's rule: a law that cannot run on this estimator's output is refused here too (the
        # target's sensor is its own, undelayed as far as the export knows)
        check_measurement(ctrl, Sensor(), estimator)
    return ctrl, plant, (estimator if args.estimator else None)


def export_command(args: argparse.Namespace) -> int:
    """Run ``hosmc export-c``; returns the exit code (bad input raises :class:`InputError`)."""
    ctrl, plant, estimator = resolve(args)
    # generate first (every translation error is raised before anything is written)
    files, manifest, _ = generate_sources(ctrl, name=args.name, plant=plant, estimator=estimator, real=args.real)
    out = Path(args.out)
    claim(out, "export-c", list(files), force=args.force, replace=args.force)  # the rule of every command
    res = export_c(ctrl, out, name=args.name, plant=plant, estimator=estimator, real=args.real)
    ops = manifest["ops_step"]
    print(f"wrote {', '.join(p.name for p in res.files)} to {out}")
    print(f"step: {ops['add_sub']} add/sub, {ops['mul']} mul, {ops['div']} div, {ops['calls']} math calls; "
          f"build the harness with: make -C {out} -f {res.name}.mk")  # fmt: skip
    return 0
