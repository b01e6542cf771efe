"""Builder options and the isolation of FMUs built from different model versions."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from xml.etree import ElementTree as ET

import pytest

from fmu_testlib import REPO, Instance, repo_env


def build(scene, out, *args, cwd=REPO, env=None):
    r = subprocess.run([sys.executable, "-m", "fmu_build", str(scene), "-o", str(out), *args],
                       cwd=cwd, env=env or repo_env(), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return out


def outputs_of(fmu):
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    return [sv.get("name") for sv in root.iter("ScalarVariable") if sv.get("causality") == "output"], root


def test_outputs_and_name_options(tmp_path):
    scene = REPO / "model" / "scenes" / "test_problem.toml"
    fmu = build(scene, tmp_path / "anchors.fmu", "--outputs", "anchors", "--name", "Longline A")
    names, root = outputs_of(fmu)
    assert names and all(n.startswith(("anchor[", "mainline.")) for n in names)
    assert "anchor[1].tension" in names and "mainline.tension_max" in names
    assert root.get("modelName") == "Longline A"
    assert root.find("CoSimulation").get("modelIdentifier").startswith("AquamoorLonglineA")
    inst = Instance(fmu).init()
    inst.step()
    assert inst.reals(["anchor[1].tension"])[0] > 0
    inst.free()


def _refused(scene, out, *args) -> str:
    r = subprocess.run([sys.executable, "-m", "fmu_build", str(scene), "-o", str(out), *args],
                       cwd=REPO, env=repo_env(), capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stdout + r.stderr
    assert not out.exists()
    return r.stderr


def test_bad_scene_fails_the_build(tmp_path):
    """A malformed TOML is reported against the user's file, with tomllib's line and column."""
    bad = tmp_path / "a_long_directory_name_for_the_scenes_of_this_farm" / "bad.toml"
    bad.parent.mkdir()
    bad.write_text('name = "x"\n[mainline\nEA = 1\n')      # line 2: the table header is not closed
    err = _refused(bad, tmp_path / "bad.fmu")
    assert err.startswith("fmu_build: error:"), err
    assert repr(str(bad)) in err and "valid TOML" in err and "line 2, column 10" in err, err
    assert "aquamoor_" not in err and "pythonfmu_" not in err   # not the copy in the build folder


def test_output_pattern_that_selects_nothing_is_refused(tmp_path):
    scene = REPO / "model" / "scenes" / "test_problem.toml"
    err = _refused(scene, tmp_path / "none.fmu", "--outputs", "nosuch*")
    assert "--outputs 'nosuch*' selects no output of scene 'test_problem'" in err, err
    assert "anchor[*].tension" in err and "anchors" in err      # what is accepted
    err = _refused(scene, tmp_path / "typo.fmu", "--outputs", "anchors,anchor[*].tensoin")
    assert "'anchor[*].tensoin' selects no output" in err and "closest: anchor[*].tension" in err, err
    assert "'anchors'" not in err                               # the valid group is not blamed


def test_check_output_patterns_names_the_closest():
    from fmu_build.builder import check_output_patterns
    names = ["anchor[1].tension", "anchor[2].tension", "node[1].position[3]", "node[2].position[3]"]
    check_output_patterns(names, ["anchors", "node[*].position[3]", "knots", "all"], "s")
    with pytest.raises(ValueError) as exc:
        check_output_patterns(names, ["node[*].postion[3]"], "s")
    assert "closest: node[*].position[*]" in str(exc.value)
    with pytest.raises(ValueError, match="'nosuch' selects no output of scene 's'\\. Accepted"):
        check_output_patterns(names, ["nosuch"], "s")


def test_two_model_versions_in_one_process(tmp_path, test_problem_fmu):
    """An FMU built from a changed copy of `model` gets other names and loads beside the first."""
    other = tmp_path / "other"
    shutil.copytree(REPO / "model", other / "model", ignore=shutil.ignore_patterns("__pycache__"))
    with open(other / "model" / "__init__.py", "a") as f:
        f.write("\nFMU_TEST_VERSION_MARK = 2\n")
    env = repo_env()
    env["PYTHONPATH"] = os.pathsep.join([str(other), env["PYTHONPATH"]])
    fmu2 = build(other / "model" / "scenes" / "test_problem.toml", tmp_path / "v2.fmu", cwd=other, env=env)
    a, b = Instance(test_problem_fmu, "v1").init(), Instance(fmu2, "v2").init()
    id_a, id_b = a.md.coSimulation.modelIdentifier, b.md.coSimulation.modelIdentifier
    assert id_a != id_b
    names = a.outputs()
    assert names == b.outputs()
    a.step(2)
    b.step(2)
    assert a.reals(names) == b.reals(names)  # same physics, separate copies
    a.free()
    b.free()
    pkgs = {m: mod for m, mod in sys.modules.items()
            if m.startswith("aquamoor_test_problem_") and m.endswith("_model")}
    marks = [hasattr(mod, "FMU_TEST_VERSION_MARK") for mod in pkgs.values()]
    assert marks.count(True) == 1 and marks.count(False) >= 1


@pytest.mark.slow
def test_data_files_travel_with_the_scene(tmp_path):
    """A scene naming data files (a measured wave record, an anchor-motion table, in a
    subfolder) builds into an FMU that carries them and steps to the in-process result."""
    import math

    from model.scene import load_scene
    from model.simulator import Simulator
    folder = tmp_path / "farm"
    (folder / "data").mkdir(parents=True)
    (folder / "data" / "eta.csv").write_text(
        "t,eta\n" + "\n".join(f"{0.25 * i},{0.3 * math.sin(0.8 * 0.25 * i)}" for i in range(200)))
    (folder / "data" / "motion.csv").write_text("t,dx,dy,dz\n0,0,0,0\n1,0.05,0,0\n2,0.05,0,0.02\n")
    text = (REPO / "model" / "scenes" / "test_problem.toml").read_text()
    text = text.replace('[wave]\ntheory = "none"', '[wave]\ntheory = "measured"\nfile = "data/eta.csv"')
    text = text.replace('position = [-5.5, 0.0, -10.0]', 'position = [-5.5, 0.0, -10.0]\nmotion = { file = "data/motion.csv" }')
    assert "data/eta.csv" in text and "data/motion.csv" in text
    scene = folder / "farm.toml"
    scene.write_text(text)
    fmu = build(scene, tmp_path / "farm.fmu")
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
    assert any(n.endswith("data/eta.csv") for n in names) and any(n.endswith("data/motion.csv") for n in names)
    os.chdir(tmp_path)                              # nothing may come from the build folder
    inst = Instance(fmu).init()
    inst.step(20)
    got = inst.reals(["anchor[1].tension", "node[1].position[3]"])
    inst.free()
    sim = Simulator(load_scene(scene))
    sim.initialize()
    for k in range(20):
        sim.advance(k * inst.dt, inst.dt)
    assert got == pytest.approx([sim.get("anchor[1].tension"), sim.get("node[1].position[3]")], rel=1e-9)


def test_a_data_file_outside_the_scene_folder_is_refused(tmp_path):
    from fmu_build.builder import scene_data_files
    scene = tmp_path / "s.toml"
    scene.write_text('[wave]\ntheory = "measured"\nfile = "../eta.csv"\n')
    with pytest.raises(ValueError, match="relative to the scene's folder"):
        scene_data_files(scene)


def test_the_fmu_carries_and_loads_the_compiled_kernels(test_problem_fmu):
    """Every kernel of model.compiled travels inside the FMU as a built extension (its generated
    C stays behind), and the FMU's own vendored copy is the one its model imports."""
    import re
    from model import compiled
    with zipfile.ZipFile(test_problem_fmu) as z:
        names = z.namelist()
    for k in compiled.KERNELS:
        assert any(re.fullmatch(rf"resources/aquamoor_\w+_model/compiled/{k}\.cpython-[^/]+\.so", n)
                   for n in names), k
    assert not any(n.endswith(".c") for n in names)
    inst = Instance(test_problem_fmu, "kernels").init()
    inst.step(1)
    loaded = [m for name, m in sys.modules.items()
              if re.fullmatch(r"aquamoor_test_problem_\w+_model\.compiled\.springs", name)]
    assert loaded and all(m.__file__.endswith(".so") and "resources" in m.__file__ for m in loaded)
    inst.free()
