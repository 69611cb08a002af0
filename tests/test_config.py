"""The typed configuration: one place for every default, and the schema, config.yaml and CLI agree with it."""

import copy

import jsonschema
import pytest
import yaml
from conftest import REPO

from ttpace.base.errors import InputError
from ttpace.cli.main import build_parser
from ttpace.params import config as C
from ttpace.params.run_settings import check_config

SCHEMA = REPO / "workflow" / "schemas" / "config.schema.yaml"


def shipped():
    return yaml.safe_load((REPO / "config.yaml").read_text())


def test_schema_file_is_generated_from_the_model():
    # Written by `python -m ttpace.params.config`; a hand edit, or a model change without regenerating, fails here.
    assert SCHEMA.read_text() == C.schema_yaml()


def test_shipped_config_is_the_documented_defaults():
    # config.yaml spells out every default: loading it changes nothing, and it names every section.
    assert C.load(shipped()).model_dump() == C.Config().model_dump()
    assert set(shipped()) >= {"course", "model", "weather", "optimizer", "studies", "report"}

    # ... and every key, so a reader sees all there is to set (three were left out:
    # course.gap_warning_m, course.spike_warning_grade, optimizer.levels.power_w). A weather
    # scenario's air is the model's unless it says otherwise: those keys are the scenario's to add.
    def keys(d, prefix=""):
        return {k for name, v in d.items() for k in
                {prefix + name} | (keys(v, f"{prefix}{name}.") if isinstance(v, dict) else set())}

    unsaid = {k for k in keys(C.Config().model_dump()) - keys(shipped()) if not k.startswith("weather.")}
    assert not unsaid


def test_shipped_configs_pass_the_schema_and_the_model():
    ci = copy.deepcopy(shipped())
    ci.update(yaml.safe_load((REPO / "config" / "ci.yaml").read_text()))
    schema = yaml.safe_load(SCHEMA.read_text())
    for cfg in (shipped(), ci):
        jsonschema.validate(cfg, schema)  # the generated schema is usable by any JSON-schema tool
        check_config(C.load(cfg))


def _parser_default(command, option):
    commands = build_parser()._subparsers._group_actions[0].choices
    steps = commands["step"]._subparsers._group_actions[0].choices  # ttpace step NAME
    sub = commands[command] if command in commands else steps[command]
    action = next(a for a in sub._actions if option in a.option_strings)
    return action, sub


@pytest.mark.parametrize("command, option", [
    ("course", "--grid-step-m"), ("course", "--slope-k"), ("course", "--radius-points"),
    ("course", "--min-segment-length-m"), ("optimize", "--seed"), ("optimize", "--n"), ("optimize", "--k"),
    ("optimize", "--level-count"), ("optimize", "--low-cp-fraction"), ("optimize", "--high-cp-fraction"),
    ("optimize", "--method"), ("study", "--seed"), ("study", "--random-winds"), ("study", "--missed"),
    ("study", "--sd-fraction"), ("study", "--directions"), ("convergence", "--ns"), ("convergence", "--repeats"),
])
def test_cli_defaults_are_the_config_defaults(command, option):
    action, sub = _parser_default(command, option)
    key = sub.get_default("_config_keys")[action.dest][1]
    # The option leaves the value to the config (None), and its help shows the config's default and key.
    assert action.default is None
    default = C.default(key)
    shown = ",".join(map(str, default)) if isinstance(default, list) else str(default)
    assert f"default: {shown}; config key {key}" in action.help
    assert C.field_info(key).description in action.help


def test_seed_default_is_the_configured_seed():
    # The example: --seed defaulted to 0 while config.yaml said 2229048.
    assert C.resolve(None, {}).optimizer.seed == shipped()["optimizer"]["seed"] == 2229048
    assert C.resolve(None, {}).studies.seed == shipped()["studies"]["seed"]


def test_options_win_over_settings_and_settings_over_defaults(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text("optimizer: {seed: 7, tree: {n: 50}}\n")
    cfg = C.resolve(str(f), {"optimizer.tree.n": ("--n", 20)})
    assert (cfg.optimizer.seed, cfg.optimizer.tree.n, cfg.optimizer.tree.k) == (7, 20, 10)


def test_text_that_reads_as_a_number_is_a_number():
    """Snakemake gives every value of a nested ``--config`` as text (its YAML base loader), and
    PyYAML reads ``5e-2`` (no dot) as text: both are numbers, as they were before true/false
    were refused where a number goes. Any alphabet names a weather (not a space)."""
    cfg = shipped()
    cfg["course"].update(grid_step_m="5")
    cfg["studies"]["missed_targets"].update(sd_fraction="5e-2")
    cfg["weather"]["föhn"] = {"wind_speed_mps": "8"}
    loaded = C.load(cfg, "config.yaml")
    assert (loaded.course.grid_step_m, loaded.studies.missed_targets.sd_fraction) == (5.0, 0.05)
    assert loaded.weather["föhn"].wind_speed_mps == 8.0


@pytest.mark.parametrize("change, named", [
    (lambda c: c.update(bogus=1), "bogus"),
    (lambda c: c["course"].update(grid_stp_m=10), "grid_stp_m"),
    (lambda c: c["course"].update(grid_step_m="ten"), "grid_step_m"),
    (lambda c: c["weather"]["calm"].update(wind_from=3), "wind_from"),
    (lambda c: c["optimizer"].update(method="annealing"), "annealing"),
    (lambda c: c["optimizer"]["levels"].update(low_cp_fraction=2.0), "high_cp_fraction"),
    (lambda c: c["report"].update(race_plan_weather="hail"), "hail"),
    (lambda c: c.update(weathers=["hail"]), "hail"),
    (lambda c: c["studies"]["missed_targets"].update(stretch_m=[8000, 1000]), "stretch_m"),
    (lambda c: c["model"]["overrides"].update(mas_kg=70), "mas_kg"),
    (lambda c: c["model"]["overrides"].update(mass_kg=-70), "mass_kg"),
    # Booleans and quoted numbers were taken as numbers (true gridded at 1 m, "5" at 5 m).
    (lambda c: c["course"].update(grid_step_m=True), "course.grid_step_m"),
    (lambda c: c["optimizer"]["levels"].update(power_w=[300, True]), "optimizer.levels.power_w"),
    (lambda c: c["studies"]["missed_targets"].update(stretch_m=[True, 5000]), "studies.missed_targets.stretch_m"),
    (lambda c: c["optimizer"].update(seed=True), "optimizer.seed"),
    # A scenario's name is a file name: "a/b" planned into a folder a/, "" a hidden ".csv".
    (lambda c: c["weather"].update({"a/b": {}}), "'a/b' cannot name a weather scenario"),
    (lambda c: c["weather"].update({"": {}}), "'' cannot name a weather scenario"),
    # 51 Cyrillic letters are 102 bytes: two such names made a file name no file system takes.
    (lambda c: c["weather"].update({"д" * 51: {}}), "cannot name a weather scenario"),
    # The race-plan weather not run: a missing input in the middle of Snakemake's DAG, before.
    (lambda c: c.update(weathers=["rain"]), "not among the weathers run"),
    (lambda c: c.update(tracks_dirs=[]), "tracks_dirs"),
    # A list names each thing once (a rider or weather twice would be planned twice into one file).
    (lambda c: c.update(weathers=["calm", "calm"]), "weathers: gives 'calm' twice"),
    (lambda c: c.update(riders=["ganna", "ganna"]), "riders: gives 'ganna' twice"),
    # The bad name said, not the race-plan weather the bad name left unknown.
    (lambda c: c.update(weather={"a/b": {}}), "'a/b' cannot name a weather scenario"),
    # An override is text, true/false or a number: "got nan" was "Input should be a valid string".
    (lambda c: c["model"]["overrides"].update(cda_m2=float("nan")), "cda_m2: Input should be a finite number"),
])
def test_bad_config_is_one_line_naming_the_key(change, named):
    cfg = shipped()
    change(cfg)
    with pytest.raises(InputError, match=named) as info:
        check_config(C.load(cfg, "config.yaml"))
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("text, refused", [
    ("a: 1\nb: 2\na: 3\n", "line 3, column 1: not valid YAML (key 'a' given twice)"),
    ("- {a: 1, a: 2}\n", "line 1, column 10: not valid YAML (key 'a' given twice)"),
    # Beside <<: a mapping's own key given twice is refused, one overriding a merged key is not.
    ("a: &x\n  k: 1\nb:\n  <<: *x\n  j: 3\n  j: 4\n", "line 6, column 3: not valid YAML (key 'j' given twice)"),
    ("a: &x\n  k: 1\nb:\n  <<: *x\n  k: 3\n", None),
    # A merged mapping that merges in turn: PyYAML flattens it in place, and a check made while
    # constructing saw its merged key twice.
    ("a: &a {x: 1}\nb: {inner: &in {<<: *a, x: 2}}\nc: {<<: *in}\n", None),
])
def test_a_key_given_twice_is_refused_and_merges_are_not(tmp_path, text, refused):
    path = tmp_path / "f.yaml"
    path.write_text(text)
    if refused is None:
        assert C.read_yaml(path, aliases=True) == yaml.safe_load(text)
    else:
        with pytest.raises(InputError) as exc:
            C.read_yaml(path, aliases=True)
        assert str(exc.value) == f"{path}: {refused}"
    if "*" in text:  # a card or config refuses aliases altogether
        with pytest.raises(InputError, match="YAML aliases"):
            C.read_yaml(path)


@pytest.mark.parametrize("letter", ["a", "д", "中"])  # 1, 2 and 3 bytes in UTF-8
def test_longest_names_allowed_still_make_files_that_can_be_written(letter, tmp_path):
    from ttpace.base.errors import atomic_output

    longest = letter
    while C.is_result_name(longest + letter):
        longest += letter
    assert len(longest) == min(64, C.RESULT_NAME_MAX_BYTES // len(letter.encode()))
    # The longest file named by two names (missed-targets-RIDER-COURSE.svg), through the
    # writer that first makes its temporary twin beside it.
    with atomic_output(tmp_path / f"missed-targets-{longest}-{longest}.svg") as tmp:
        tmp.write_text("x")
    assert (tmp_path / f"missed-targets-{longest}-{longest}.svg").read_text() == "x"
