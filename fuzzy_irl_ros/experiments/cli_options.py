"""The experiments' shared command-line options: argparse types that fail with one clear line, and the
options every experiment (maze, mountain car, soccer) or several of them offer. Method, reading, feature-map
and Q-learner choices come from their registries (engine.methods, engine.readings)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from ..engine.methods import FEATURE_MAPS, Q_LEARNERS, method_names, methods_help, needing_a_model
from ..engine.readings import READINGS
from .runner import add_backend_args


# ------------------------------------------------------------------ argparse types
def comma_list(choices):
    """An argparse type: comma-separated items of ``choices``, else one clear error."""
    def parse(text):
        items = [t.strip() for t in text.split(",") if t.strip()]
        bad = [t for t in items if t not in choices]
        if bad or not items:
            raise argparse.ArgumentTypeError(f"choose from {', '.join(choices)} (got {text!r})")
        return items
    return parse


def int_at_least(low: int):
    """An argparse type: a whole number >= ``low``, else one clear error."""

    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected a number >= {low}, got {value}")
        return value

    return parse


positive_int = int_at_least(1)
nonnegative_int = int_at_least(0)


def positive_int_list(text):
    """An argparse type: comma-separated whole numbers >= 1, else one clear error."""
    try:
        values = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, got {text!r}") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected numbers >= 1, got {text!r}")
    return values


def positive_float(text):
    """An argparse type: a number > 0, else one clear error."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {value}")
    return value


def positive_float_list(text):
    """An argparse type: comma-separated numbers > 0 (repeats dropped), else one clear error."""
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers > 0, got {text!r}")
    return list(dict.fromkeys(positive_float(t) for t in items))


# ------------------------------------------------------------------ options
def add_common_options(p: argparse.ArgumentParser, default_methods: str, *, baselines: Sequence[tuple[str, str]] = ()
                       ) -> None:
    """Options shared by every experiment (maze, mountain car, soccer). ``--methods`` offers every IRL method
    of engine.methods, plus the experiment's ``baselines`` (name, one-line help) that are not IRL methods."""
    choices = (*method_names(), *(name for name, _ in baselines))
    kinds = "methods" if baselines else "IRL methods"
    extra = "".join(f"; {name}: {text}" for name, text in baselines)
    p.add_argument("--methods", type=comma_list(choices), default=default_methods.split(","),
                   help=f"comma-separated {kinds} from {', '.join(choices)} (default {default_methods}): "
                        f"{methods_help()}{extra}")
    p.add_argument("--seeds", type=positive_int, default=100, help="seeds per method (default 100)")
    p.add_argument("--first-seed", type=int, default=0, help="first seed (default 0)")
    add_backend_args(p, positive_int)  # --jobs, --backend, --address
    p.add_argument("--max-iterations", type=positive_int, default=300,
                   help="cap on IRL iterations; a run that has not matched by then is a failure (default 300)")
    p.add_argument("--epsilon", type=float, default=1e-3, help="also record the first iteration with ‖μ_E − μ_i‖₂ ≤ ε")
    p.add_argument("--readings", type=comma_list(tuple(READINGS)), default=["paper", "ours"],
                   help="decision sets on the paper's ambiguities, see docs/method.md (default paper,ours)")
    p.add_argument("--out", type=Path, default=None, help="output folder for CSV and PNG files")
    p.add_argument("--json", type=Path, default=None, help="write all runs as JSON to this file")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_features_option(p, help="feature map Φ for every method: 'auto' (default) is the paper's pairing, fuzzy "
                                "memberships (and the membership-weighted Q-learner where there is one) for the fuzzy "
                                "method and one-hot cells for the others; 'onehot' or 'fuzzy' forces that map for all "
                                "methods, so the feature map and the update rule can be measured separately (e.g. "
                                "projection with fuzzy features; fuzzy with onehot is the dissimilarity rule); where "
                                "there is a --q-learner option, its 'auto' Q-learner follows this choice")


def add_features_option(p: argparse.ArgumentParser, *, help: str) -> None:
    """``--features`` (engine.methods.FEATURE_MAPS)."""
    p.add_argument("--features", choices=FEATURE_MAPS, default="auto", help=help)


def add_q_learner_option(p: argparse.ArgumentParser, *, help: str | None = None) -> None:
    """``--q-learner`` (engine.methods.Q_LEARNERS), for the experiments that have a membership-weighted Q-learner
    (mountain car, soccer; the maze's Q is tabular on its cells, so the maze does not offer it)."""
    p.add_argument("--q-learner", choices=Q_LEARNERS, default="auto",
                   help=help or "Q-learner for every method, separate from the feature map: 'auto' (default) follows "
                                "the feature map (the membership-weighted Q-learner where Φ is fuzzy — the fuzzy "
                                "method, or --features fuzzy — and tabular Q over the crisp cells where it is "
                                "one-hot); 'crisp' forces tabular Q over the cells (the cell containing x, weight 1), "
                                "'fuzzy' the membership-weighted Q(x,a) = Σ_c m_c(x) Q[c,a]. The reward R = ω·φ and μ "
                                "always use the feature map")


def add_q_learning_options(p: argparse.ArgumentParser, *, alpha: float, gamma: float, note: str) -> None:
    """Q-learning rate, discount and exploration, with an experiment's own defaults (``note`` says whose)."""
    p.add_argument("--alpha", type=float, default=alpha, help=f"Q-learning rate (default {alpha}{note})")
    p.add_argument("--gamma", type=float, default=gamma, help=f"discount (default {gamma}{note})")
    p.add_argument("--exploration", type=float, default=0.05,
                   help="ε-greedy exploration rate (default 5%%, Table 1)")


def features_note(features: str, q_learner: str = "auto") -> str:
    """The table header's mention of a forced feature map and Q-learner ("" for the paper's pairing, ``auto``)."""
    note = "" if features == "auto" else f", {features} features for every method"
    return note + ("" if q_learner == "auto" else f", {q_learner} Q-learner for every method")


def refuse_model_based(methods, where: str, hint: str = "") -> str | None:
    """The error line for ``methods`` an experiment without a known tabular model cannot run, or None."""
    needing = needing_a_model(methods)
    if not needing:
        return None
    return (f"error: {', '.join(needing)} {'needs' if len(needing) == 1 else 'need'} a known tabular model; "
            f"not available for {where}"
            + (f" ({hint})" if hint else ""))
