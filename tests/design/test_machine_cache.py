"""The co-design's CasADi function cache: in the checkout's build/ folder when not installed, and a corrupted
cache file is derived again, not a crash."""

import shutil

import casadi as ca

import hmgen
from hmgen.codegen import cbuild
from hmgen.design.machine import model as dm_model


def test_cache_lives_in_the_checkouts_build_folder(monkeypatch):
    monkeypatch.delenv("HMGEN_CACHE", raising=False)
    assert not hmgen.INSTALLED
    assert dm_model.cache_dir() == cbuild.BUILD / "cache" / "design_machine"


def test_corrupted_cache_file_is_derived_again(monkeypatch, tmp_path):
    good = dm_model.load_model("fivebar")          # the real cache (derived once if absent)
    src = dm_model.cache_dir() / f"fivebar-{dm_model._key('fivebar')}"
    monkeypatch.setenv("HMGEN_CACHE", str(tmp_path))
    dst = dm_model.cache_dir() / src.name
    shutil.copytree(src, dst)
    (dst / "mass_matrix.casadi").write_bytes(b"\x00 not a casadi file \x00" * 7)
    derived = []

    class Fake:   # stands in for the SymPy derivation (~15 s): hands back the good Functions
        def function(self, n):
            return good.functions[n]

        def raw(self, n):
            assert n == "dependent_angles"
            return good.guard

    def fake_casadi_model(mech):
        derived.append(mech)
        return Fake()

    import hmgen.codegen.casadi_model as cm

    monkeypatch.setattr(cm, "casadi_model", fake_casadi_model)
    dm_model.load_model.cache_clear()
    try:
        m = dm_model.load_model("fivebar")
    finally:
        dm_model.load_model.cache_clear()
    assert derived == ["fivebar"]
    assert isinstance(ca.Function.load(str(dst / "mass_matrix.casadi")), ca.Function)   # rewritten, readable
    assert m.f("mass_matrix").n_in() == good.f("mass_matrix").n_in()
