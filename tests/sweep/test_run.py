"""Running a sweep into its store in this process: skip, retry, record failures, refuse a
store of another sweep, resume after an interrupt; gather into one Dataset; the CLI."""

import json

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from wetgas.cli.main import app
from wetgas.runs.config import RunConfig
from wetgas.runs.simulate import run_config
from wetgas.sweep import SweepError, gather, open_store, parse_sweep, run_sweep, status
from wetgas.sweep.store import Store

#: one dense elastic gas and one at restitution 0.1, which collapses (a genuine failure)
TEXT = """
command = "simulate"
[base]
dim = 2
n = 20
density = 0.5
model = "dry"
temperature = 1.0
collisions = 20000
[sweep]
grid = { restitution = [1.0, 0.1] }
seeds = [1, 2]
"""


def files(store):
    return sorted(p.relative_to(store).as_posix() for p in store.rglob("*") if p.is_file())


def test_failures_are_recorded_the_rest_finishes_and_a_rerun_retries_only_them(tmp_path):
    spec = parse_sweep(TEXT)
    store = tmp_path / "store"
    seen = []
    counts = run_sweep(spec, store, progress=seen.append)
    assert counts == {"tasks": 4, "done": 2, "skipped": 0, "failed": 2}
    assert seen[0]["to_run"] == 4 and seen[-1]["eta_s"] == 0.0
    st = status(store)
    assert (st["done"], st["failed"], st["pending"]) == (2, 2, 0)
    assert all("InelasticCollapse" in e for e in st["errors"].values())
    record = json.loads(next((store / "failed").iterdir()).read_text())
    assert "Traceback" in record["traceback"] and record["provenance"]["host"]
    # the elastic tasks are the runs themselves: the stored summary is run_config's
    for h in Store(store).done():
        ds = Store(store).read_result(h)
        ref = run_config(RunConfig.from_dict(spec.tasks[h].config), catch_sigint=False)
        assert int(ds["collisions"]) == ref["collisions"]
        assert float(ds["temperature"]) == ref["temperature"]
        assert np.array_equal(ds["bond_histogram"].values, ref["bond_histogram"])
        assert ds.attrs["config_hash"] == h and ds.attrs["wetgas_version"]
        assert RunConfig.from_dict(
            __import__("tomllib").loads(ds.attrs["config_toml"])).config_hash() == h
    before = {p: (store / p).stat().st_mtime_ns for p in files(store) if p.startswith("tasks")}
    again = run_sweep(spec, store)
    assert again == {"tasks": 4, "done": 0, "skipped": 2, "failed": 2}
    assert {p: (store / p).stat().st_mtime_ns for p in before} == before  # not rewritten
    assert not [p for p in files(store) if "/." in p or p.startswith(".")]  # no temp files


def test_gathered_dataset_marks_failures_and_matches_its_netcdf_file(tmp_path):
    store = tmp_path / "store"
    run_sweep(parse_sweep(TEXT), store)
    ds = open_store(store)
    assert dict(ds.sizes)["restitution"] == 2 and dict(ds.sizes)["seed"] == 2
    assert list(ds["restitution"].values) == [1.0, 0.1]
    assert list(ds["task_status"].sel(restitution=0.1).values) == ["failed", "failed"]
    assert np.all(np.isnan(ds["temperature"].sel(restitution=0.1)))
    assert np.all(ds["collisions"].sel(restitution=1.0) == 20000)
    assert ds.attrs["command"] == "simulate" and "restitution" in ds.attrs["sweep_toml"]
    assert float(ds["config_temperature"].sel(restitution=1.0, seed=1)) == 1.0
    out = gather(store, tmp_path / "sub" / "all.nc")
    with xr.open_dataset(out, engine="h5netcdf") as back:
        xr.testing.assert_identical(back.load().drop_attrs(), ds.drop_attrs())
        assert back.attrs["sweep_hash"] == ds.attrs["sweep_hash"]


def test_gather_pads_spectra_of_different_lengths(tmp_path):
    text = TEXT.replace("grid = { restitution = [1.0, 0.1] }", "grid = { n = [20, 24] }") \
        .replace("n = 20\n", "")
    spec = parse_sweep(text)
    st = Store.create_or_open(tmp_path / "s", spec)
    for h, task in spec.tasks.items():
        k = 2 * 2 * task.config["n"]
        summary = {"exponents": list(np.linspace(1, -1, k)), "h": 0.5 * task.config["n"],
                   "theory": {"paper": {"A": 0.5}}, "label": "x", "maybe": None}
        st.write_result({"hash": h, "summary": summary, "provenance": {"host": "h"}},
                        "simulate", RunConfig.from_dict(task.config).to_toml())
    ds = open_store(tmp_path / "s")
    assert ds["exponents"].dims == ("n", "seed", "exponent") and ds.sizes["exponent"] == 96
    assert np.all(np.isnan(ds["exponents"].sel(n=20).values[:, 80:]))
    assert np.all(np.isfinite(ds["exponents"].sel(n=24).values))
    assert float(ds["theory_paper_A"].sel(n=20, seed=2)) == 0.5
    assert ds.attrs["label"] == "x" and ds.attrs["host"] == "h"  # constant: attributes
    assert np.all(np.isnan(ds["maybe"]))


def test_an_interrupted_sweep_continues_where_it_stopped(tmp_path):
    spec = parse_sweep(TEXT.replace("[1.0, 0.1]", "[1.0, 0.99]"))
    store = tmp_path / "s"

    def stop_after_two(info):
        if info["done"] == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, store, progress=stop_after_two)
    assert len(Store(store).done()) == 2
    assert run_sweep(spec, store) == {"tasks": 4, "done": 2, "skipped": 2, "failed": 0}


def test_a_store_of_another_sweep_is_refused_and_left_alone(tmp_path):
    store = tmp_path / "s"
    run_sweep(parse_sweep(TEXT.replace("[1.0, 0.1]", "[1.0]")), store)
    before = {p: (store / p).read_bytes() for p in files(store)}
    with pytest.raises(SweepError, match="the store of this sweep") as err:
        run_sweep(parse_sweep(TEXT.replace("[1.0, 0.1]", "[1.0, 0.99]")), store)
    assert err.value.name == "store"
    assert {p: (store / p).read_bytes() for p in files(store)} == before
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(SweepError, match="holds other files"):
        run_sweep(parse_sweep(TEXT), tmp_path / "other")
    assert files(tmp_path / "other") == ["notes.txt"]


runner = CliRunner()


def write(tmp_path, text, name="sw.toml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_cli_run_status_gather(tmp_path):
    sw = write(tmp_path, TEXT)
    store = str(tmp_path / "store")
    res = runner.invoke(app, ["sweep", "run", sw, "--store", store, "--json"])
    assert res.exit_code == 1, res.output  # two tasks failed, the others finished
    assert json.loads(res.stdout) == {"tasks": 4, "done": 2, "skipped": 0, "failed": 2}
    assert "2/4 tasks" in res.stderr and "ETA" in res.stderr and "sweep status" in res.stderr
    res = runner.invoke(app, ["sweep", "status", store, "--json"])
    assert res.exit_code == 0 and json.loads(res.stdout)["failed"] == 2
    res = runner.invoke(app, ["sweep", "status", store])
    assert res.exit_code == 0 and "InelasticCollapse" in res.stdout
    res = runner.invoke(app, ["sweep", "gather", store, "--out", str(tmp_path / "g.nc")])
    assert res.exit_code == 0 and (tmp_path / "g.nc").stat().st_size > 0


@pytest.mark.parametrize("args, words", [
    (["--executor", "threads"], "invalid executor"),
    (["--workers", "0", "--executor", "processes"], "invalid workers"),
    (["--workers", "2"], "with executor serial"),
    (["--executor", "processes", "--scheduler", "tcp://127.0.0.1:9"], "executor dask only"),
    (["--scheduler", "nonsense"], "PROTOCOL://HOST:PORT"),
])
def test_cli_bad_executor_flags_exit_2_and_write_nothing(tmp_path, args, words):
    sw = write(tmp_path, TEXT)
    res = runner.invoke(app, ["sweep", "run", sw, "--store", str(tmp_path / "s"), *args])
    assert res.exit_code == 2 and words in res.stderr, res.output
    assert "Traceback" not in res.output and not (tmp_path / "s").exists()


def test_cli_bad_files_and_stores_exit_2(tmp_path):
    bad = write(tmp_path, TEXT.replace("restitution = [1.0, 0.1]",
                                       "restitution = [1.0, 1.5]"), "bad.toml")
    res = runner.invoke(app, ["sweep", "run", bad, "--store", str(tmp_path / "s")])
    assert res.exit_code == 2 and "restitution = 1.5" in res.stderr and "bad.toml" in res.stderr
    assert not (tmp_path / "s").exists()
    res = runner.invoke(app, ["sweep", "run", str(tmp_path / "none.toml"), "--store", "x"])
    assert res.exit_code == 2 and "none.toml" in res.stderr
    afile = tmp_path / "afile"
    afile.write_text("")
    res = runner.invoke(app, ["sweep", "run", write(tmp_path, TEXT), "--store", str(afile)])
    assert res.exit_code == 2 and "this is a file" in res.stderr
    res = runner.invoke(app, ["sweep", "status", str(tmp_path)])
    assert res.exit_code == 2 and "no store.json" in res.stderr
    res = runner.invoke(app, ["sweep", "gather", str(tmp_path), "--out", "x.nc"])
    assert res.exit_code == 2 and "Traceback" not in res.output


def test_cli_scheduler_that_does_not_answer(tmp_path, monkeypatch):
    import time

    import wetgas.sweep.executors as ex

    assert ex.CONNECT_TIMEOUT_S <= 5  # the CLI's whole answer stays within 10 s
    monkeypatch.setattr(ex, "CONNECT_TIMEOUT_S", 1)
    t0 = time.perf_counter()
    res = runner.invoke(app, ["sweep", "run", write(tmp_path, TEXT), "--store",
                              str(tmp_path / "s"), "--scheduler", "tcp://127.0.0.1:9"])
    assert res.exit_code == 2 and "no answer within 1 s" in res.stderr, res.output
    assert time.perf_counter() - t0 < 10 and not (tmp_path / "s").exists()


def test_task_files_round_trip_every_kind_of_summary_value(tmp_path):
    spec = parse_sweep(TEXT)
    h, task = next(iter(spec.tasks.items()))
    summary = {"flag": True, "off": False, "count": 2**40 + 1, "x": 0.1 + 0.2, "none": None,
               "neg": -np.inf, "name": "rescale", "spectrum": [1.5, -np.inf, np.nan],
               "theory": {"flux": {"A": 0.5247}}, "config": {"n": 20}, "config_hash": h,
               "provenance": {"host": "copied"}}
    st = Store.create_or_open(tmp_path / "s", spec)
    st.write_result({"hash": h, "summary": summary, "provenance": {"host": "w", "pid": 7}},
                    "simulate", RunConfig.from_dict(task.config).to_toml())
    ds = st.read_result(h)
    assert ds["flag"].dtype == bool and bool(ds["flag"]) and not bool(ds["off"])
    assert ds["count"].dtype == np.int64 and int(ds["count"]) == 2**40 + 1
    assert float(ds["x"]) == 0.1 + 0.2 and np.isnan(ds["none"]) and float(ds["neg"]) == -np.inf
    assert str(ds["name"].values) == "rescale" and float(ds["theory_flux_A"]) == 0.5247
    assert np.array_equal(ds["spectrum"].values, [1.5, -np.inf, np.nan], equal_nan=True)
    assert ds["spectrum"].dims == ("spectrum_index",)
    # the summary's own copies of the configuration and provenance are not variables
    assert not {"config_n", "config_hash", "provenance_host"} & set(ds.data_vars)
    assert ds.attrs["host"] == "w" and ds.attrs["pid"] == 7 and ds.attrs["config_hash"] == h


def test_any_concurrent_futures_executor_is_used_and_left_running(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    spec = parse_sweep(TEXT.replace("[1.0, 0.1]", "[1.0]"))
    run_sweep(spec, tmp_path / "serial")
    with ThreadPoolExecutor(max_workers=2) as pool:
        assert run_sweep(spec, tmp_path / "threads", executor=pool)["done"] == 2
        assert pool.submit(lambda: 1).result() == 1  # still usable
    for h in spec.tasks:
        a, b = Store(tmp_path / "serial").read_result(h), Store(tmp_path / "threads").read_result(h)
        assert float(a["temperature"]) == float(b["temperature"])


def test_task_files_of_the_earlier_layouts_are_read(tmp_path):
    from wetgas.sweep.store import summary_dataset, unpack

    result = {"hash": "h", "summary": {"x": 0.5, "k": 3, "on": True, "name": "rescale",
                                       "exponents": [1.0, -1.0]},
              "provenance": {"host": "w"}}
    plain = summary_dataset(result, "lyapunov", "dim = 2\n")
    keys_in_attrs = xr.Dataset(
        {"real": ("real_key", [0.5]), "integer": ("integer_key", [3, 1]),
         "text": ("text_key", np.array(["rescale"], dtype=object)),
         "exponents": ("exponent", [1.0, -1.0])},
        attrs={**plain.attrs, "real_keys": "x", "integer_keys": "k on", "text_keys": "name",
               "bool_keys": "on"})
    for layout in (plain, keys_in_attrs):
        path = tmp_path / "t.nc"
        layout.to_netcdf(path, engine="h5netcdf")
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            back = unpack(ds.load())
        assert float(back["x"]) == 0.5 and int(back["k"]) == 3 and bool(back["on"])
        assert str(back["name"].values) == "rescale" and back.attrs["host"] == "w"
        assert list(back["exponents"].values) == [1.0, -1.0]
