"""The README is the user's manual: it names every field a user can set (the robot's, the
run's, a scenario file's), every architecture, suite and exit code, and cites only
documents that exist."""

from __future__ import annotations

import re
from dataclasses import fields
from pathlib import Path

import trinav as tn
from trinav.lab import cli
from trinav.lab import scenarios as S
from trinav.sim import scenario as record

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_every_robot_and_run_field_is_documented():
    for f in fields(tn.Robot):
        assert f"`{f.name}`" in README, f.name
    for f in fields(tn.NavConfig):
        assert f"`{f.name}`" in README, f.name


def test_every_scenario_file_field_is_documented():
    for name in record._FIELDS + record._SHAPE_FIELDS + record._MAP_FIELDS:
        assert re.search(rf"\b{name}\b", README), name


def test_architectures_suites_and_exit_codes_are_documented():
    for name in tn.ARCHITECTURES:
        assert f"`{name}`" in README, name
    for kind in S.SUITE_KINDS:
        assert f"`{kind}`" in README, kind
    for code in (cli.EXIT_OK, cli.EXIT_BAD_INPUT, cli.EXIT_USAGE, cli.EXIT_FAILED, 130):
        assert f"{code} " in README


def test_cited_documents_exist():
    for link in re.findall(r"\]\(([^)#]+)\)", README):
        if not link.startswith("http"):
            assert (ROOT / link).exists(), link
    for doc in ROOT.glob("docs/*.md"):
        for link in re.findall(r"\]\(([^)#]+)\)", doc.read_text(encoding="utf-8")):
            if not link.startswith("http"):
                assert (doc.parent / link).exists() or (ROOT / link).exists(), (doc.name, link)


def test_no_work_log_in_the_manual():
    hashes = re.findall(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b", README)
    assert not hashes, hashes
    for word in ("commit ", "this session", "last session", "TODO"):
        assert word not in README, word
