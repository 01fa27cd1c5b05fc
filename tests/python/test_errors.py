"""The core's input errors arrive in Python as ctrkit.errors' classes (one translation, in the
bindings), so the command line exits 2 on them wherever the core found them."""

import numpy as np
import pytest

import ctrkit
from ctrkit import _core
from ctrkit.errors import InputError, ModelFileError, PlantFileError, RobotFileError, SceneError


def test_file_errors_are_the_python_classes(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("nothing: here\n")
    for load, cls in ((_core.load_robot_file, RobotFileError), (_core.load_plant_file, PlantFileError),
                      (_core.load_scene_file, SceneError), (_core.load_model_file, ModelFileError)):
        with pytest.raises(cls) as info:
            load(str(bad))
        assert str(bad) in str(info.value)


def test_an_argument_the_core_refuses_is_an_input_error(dupont):
    with pytest.raises(InputError, match="expected 5 joint values"):
        dupont.core.place(np.zeros(3))
    with pytest.raises(InputError, match="twist guess must have 3 values"):
        dupont.fk(dupont.home(), twist_guess=[0.0, 0.0])
    with pytest.raises(InputError, match="distal angles must be finite"):
        dupont.tip_ivp([[np.nan, 0.0]], [[-0.02]])
    desc = _core.RobotDescription(dupont.core.description)
    tubes = desc.tubes
    sections = tubes[1].sections
    sections[0].bending_stiffness = -1.0
    tubes[1].sections = sections
    desc.tubes = tubes
    with pytest.raises(InputError):
        _core.Robot(desc)


def test_inside_a_loader_the_file_is_named_once(tmp_path, twotube):
    """A model file error raised inside the loader's checks is not wrapped a second time."""
    from ctrkit.fitting import fit_model

    data = bytearray(fit_model(twotube).model.save(tmp_path / "twotube.ctrkmodel").read_bytes())
    at = data.find(b'"ctrkit-model"')
    data[at:at + 14] = b'"ctrkit-other"'
    import struct
    import zlib

    data[-4:] = struct.pack("<I", zlib.crc32(bytes(data[:-4])) & 0xFFFFFFFF)
    broken = tmp_path / "other.ctrkmodel"
    broken.write_bytes(bytes(data))
    with pytest.raises(ModelFileError) as info:
        ctrkit.model.load_model(broken)
    assert str(info.value) == f"{broken}: header format is not 'ctrkit-model'"
