"""config.yaml against its schema: the shipped config passes, unknown or mistyped keys are named."""

import copy

import pytest
import yaml
from conftest import REPO
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

SCHEMA = str(REPO / "workflow" / "schemas" / "config.schema.yaml")


def shipped():
    return yaml.safe_load((REPO / "config.yaml").read_text())


def test_shipped_configs_are_valid():
    validate(shipped(), SCHEMA)
    ci = copy.deepcopy(shipped())
    ci.update(yaml.safe_load((REPO / "config" / "ci.yaml").read_text()))
    validate(ci, SCHEMA)


def test_defaults_fill_a_minimal_config():
    config = {}
    validate(config, SCHEMA, set_default=True)
    assert config["course"]["grid_step_m"] == 10 and config["optimizer"]["method"] == "best"


@pytest.mark.parametrize("change, named", [
    (lambda c: c.update(bogus=1), "bogus"),
    (lambda c: c["course"].update(grid_stp_m=10), "grid_stp_m"),
    (lambda c: c["course"].update(grid_step_m="ten"), "ten"),
    (lambda c: c["weather"]["calm"].update(wind_from=3), "wind_from"),
    (lambda c: c["optimizer"].update(method="annealing"), "annealing"),
])
def test_bad_keys_are_named(change, named):
    config = shipped()
    change(config)
    with pytest.raises(WorkflowError, match=named):
        validate(config, SCHEMA)
