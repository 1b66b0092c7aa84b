"""`pipeline compare` beside OpenImageIO's own idiff, on the same files and options: the same exit status, the
same numbers (mean, RMS, PSNR, the largest error and where, failing and warning pixels) and the same output, line
for line, and the same -o difference images."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from pipeline.cli import main


def _idiff() -> str | None:
    """The idiff of the OpenImageIO wheel installed beside this Python (its console script, or the wheel's bin/)."""
    found = shutil.which("idiff", path=str(Path(sys.executable).parent))
    bundled = Path(oiio.__file__).parent / "bin" / "idiff"
    return found or (str(bundled) if bundled.is_file() else None)


IDIFF = _idiff()
pytestmark = pytest.mark.skipif(IDIFF is None, reason="no idiff: the OpenImageIO wheel's command-line tools are "
                                "not installed beside this Python, nor in the wheel's bin/ folder")

NAN_AT = (3, 2, 1)       # x, y, channel of the NaN in f_nan.exr and f_nan.tif


def _write(path: Path, pixels: np.ndarray, fmt: str | None = None) -> None:
    """Write pixels as they are (alpha straight), in their own type unless ``fmt`` names another."""
    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, fmt or {"uint8": "uint8", "uint16": "uint16"}.get(str(pixels.dtype), "float"))
    spec.attribute("oiio:UnassociatedAlpha", 1)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec) and out.write_image(np.ascontiguousarray(pixels)), oiio.geterror()
    out.close()


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    """The image files of the cases, in one folder."""
    d = tmp_path_factory.mktemp("idiff")
    rng = np.random.default_rng(2024)
    a = rng.integers(0, 256, (24, 32, 4), dtype=np.uint8)
    a[..., 3] = np.where(rng.random((24, 32)) < 0.8, 255, rng.integers(0, 255, (24, 32)))   # some translucent
    a[12, 30] = (100, 100, 100, 255)
    _write(d / "a.png", a)
    _write(d / "same.png", a)
    near = a.astype(np.int16)
    steps = rng.random(a[..., :3].shape) < 0.02                  # about 1% of the values one step off
    near[..., :3][steps] += np.where(near[..., :3][steps] < 128, 1, -1)
    for x, y, step in ((5, 1, 2), (6, 1, 3), (7, 2, -3), (20, 9, 2), (21, 9, 3)):
        near[y, x, 0] = np.clip(near[y, x, 0] + step, 0, 255)
    near[12, 30, 1] += 40                                      # one clearly largest
    _write(d / "near.png", near.astype(np.uint8))
    hidden = a.copy()
    hidden[0, 0, 3] = 0
    _write(d / "a_clear.png", hidden)
    hidden[0, 0, :3] ^= 0x55                                    # only the colour under zero alpha differs
    _write(d / "a_clear_other.png", hidden)
    _write(d / "small.png", a[:20, :28])
    _write(d / "rgb.png", a[..., :3])
    _write(d / "grey.png", a[..., :1])
    wide = a.astype(np.uint16) * 257
    wide[3, 4, 2] += 1 if wide[3, 4, 2] < 65535 else -1
    _write(d / "a16.png", wide)
    f = (rng.random((16, 20, 3)) * 1.5 - 0.2).astype(np.float32)    # HDR values and negative ones
    _write(d / "f.exr", f)
    _write(d / "f.tif", f)
    f_near = f.copy()
    f_near[rng.random(f.shape) < 0.05] += np.float32(0.003)
    f_near[7, 8, 2] += np.float32(0.2)
    _write(d / "f_near.exr", f_near)
    x, y, c = NAN_AT
    f_nan = f.copy()
    f_nan[y, x, c] = np.nan
    _write(d / "f_nan.exr", f_nan)
    _write(d / "f_nan.tif", f_nan)
    f_nans = f_near.copy()
    f_nans[0, 1, 0] = f_nans[5, 5, 1] = f_nans[5, 6, 1] = np.nan
    f_nans[9, 9, 2], f_nans[10, 0, 0] = np.inf, -np.inf
    _write(d / "f_nans.exr", f_nans)
    f_nans[10, 0, 0] = np.inf                                  # inf against -inf: the same kind, equal
    _write(d / "f_nans2.exr", f_nans)
    (d / "folder").mkdir()
    shutil.copy(d / "a.png", d / "folder" / "near.png")
    frames = [rng.integers(0, 256, (8, 10, 3), dtype=np.uint8) for _ in range(3)]
    out = oiio.ImageOutput.create(str(d / "anim.gif"))
    specs = [oiio.ImageSpec(10, 8, 3, "uint8") for _ in frames]
    assert out.open(str(d / "anim.gif"), specs)
    for i, frame in enumerate(frames):
        assert (not i or out.open(str(d / "anim.gif"), specs[i], "AppendSubimage")) and out.write_image(frame)
    out.close()
    _write(d / "frame0.png", frames[0])
    return d


# id: options and files, idiff's exit status, and a line idiff prints that shows the case does what it says.
CASES = {
    "identical": (["-v", "a.png", "same.png"], 0, "Max error  = 0\n"),
    "one-step-and-more": (["near.png", "a.png"], 2, "Max error  = 0.156863 @ (30, 12, G)"),
    "fail-over-one-step": (["-v", "-fail", "0.004", "near.png", "a.png"], 2, "4 pixels (0.521%) over 0.004"),
    "allowfailures": (["-fail", "0.004", "-allowfailures", "10", "near.png", "a.png"], 0, None),
    "allowfailures-too-few": (["-fail", "0.004", "-allowfailures", "3", "near.png", "a.png"], 2, None),
    "fail-1-warn": (["-fail", "1", "-warn", "0.004", "near.png", "a.png"], 0, None),
    "fail-1-hardwarn": (["-fail", "1", "-hardwarn", "0.5", "near.png", "a.png"], 0, None),
    "failpercent-warn": (["-failpercent", "50", "-warn", "0.004", "near.png", "a.png"], 1, None),
    "failpercent-hardwarn": (["-failpercent", "50", "-warn", "1", "-hardwarn", "0.1", "near.png", "a.png"], 1, None),
    "failpercent-warnpercent": (["-failpercent", "50", "-warnpercent", "50", "near.png", "a.png"], 0, None),
    "hardfail": (["-failpercent", "50", "-hardfail", "0.1", "near.png", "a.png"], 2, None),
    "hardfail-under-allowfailures": (["-hardfail", "0.1", "-allowfailures", "1000", "near.png", "a.png"], 0, None),
    "fail-exactly-one-step": (["-v", "-fail", "0.00392156862745098", "near.png", "a.png"], 2, None),
    "failrelative": (["-v", "-failrelative", "0.05", "near.png", "a.png"], 2, None),
    "warnrelative": (["-failpercent", "100", "-warnrelative", "0.02", "near.png", "a.png"], 1, None),
    "fail-negative-identical": (["-v", "-fail", "-1", "a.png", "same.png"], 0, "0 pixels (0%) over -1"),
    "fail-negative": (["-fail", "-1", "near.png", "a.png"], 2, None),
    "hardfail-negative-identical": (["-hardfail", "-1", "a.png", "same.png"], 0, None),
    "hardfail-negative-nothing-fails": (["-fail", "1", "-hardfail", "-1", "near.png", "a.png"], 0, None),
    "allowfailures-negative": (["-allowfailures", "-1", "near.png", "a.png"], 0, None),
    "fail-nan": (["-fail", "nan", "near.png", "a.png"], 2, "over nan\nFAILURE"),
    "hardfail-nan": (["-failpercent", "50", "-warnpercent", "50", "-hardfail", "nan", "near.png", "a.png"], 0, None),
    "failpercent-nan": (["-failpercent", "nan", "near.png", "a.png"], 1, None),
    "warn-nan": (["-failpercent", "100", "-warn", "nan", "near.png", "a.png"], 1, None),
    "size-smaller-first": (["small.png", "a.png"], 2, "(29, 0, A)  values are 0, 0, 0, 0 vs"),
    "size-larger-first": (["a.png", "small.png"], 2, None),
    "rgb-against-rgba": (["rgb.png", "a.png"], 2, None),
    "rgba-against-rgb": (["a.png", "rgb.png"], 2, None),
    "grey-against-rgba": (["grey.png", "a.png"], 2, None),
    "colour-under-zero-alpha": (["-v", "a_clear_other.png", "a_clear.png"], 0, "Max error  = 0\n"),
    "premultiplied": (["a_clear.png", "a.png"], 2, None),
    "16-bit-against-8-bit": (["-v", "a16.png", "a.png"], 2, None),
    "float-exr": (["f_near.exr", "f.exr"], 2, None),
    "float-exr-percent": (["-fail", "0.01", "-failpercent", "5", "-warnpercent", "20", "f_near.exr", "f.exr"], 0, None),
    "float-exr-warn": (["-fail", "0.01", "-failpercent", "5", "-warn", "0.001", "f_near.exr", "f.exr"], 1, None),
    "nan-pixel-exr": (["-v", "f_nan.exr", "f.exr"], 0, "Mean error = 0\n  RMS error = 0\n  Peak SNR = inf\n"
                      f"  Max error  = inf @ ({NAN_AT[0]}, {NAN_AT[1]}, G)"),
    "nan-pixel-second": (["-v", "f.exr", "f_nan.exr"], 0, "Max error  = inf"),
    "nan-pixel-tiff": (["-v", "f_nan.tif", "f.tif"], 0, "Max error  = inf"),
    "nans-and-infs": (["-v", "f_nans.exr", "f.exr"], 2, None),
    "nans-facing-nans": (["-v", "f_nans2.exr", "f_nans.exr"], 0, None),
    "quiet-failure": (["-q", "near.png", "a.png"], 2, None),
    "quiet-pass": (["-q", "a.png", "same.png"], 0, None),
    "double-dash": (["--fail", "0.004", "--allowfailures", "10", "near.png", "a.png"], 0, None),
    "folder": (["near.png", "folder"], 2, 'and "folder/near.png"'),
    "missing-file": (["missing.png", "a.png"], 4, None),
    "subimages": (["anim.gif", "frame0.png"], 2, "Only compared the first subimage (of 3 and 1, respectively)"),
}

NUMBERS = re.compile(r"  Mean error = (?P<mean>\S+)\n  RMS error = (?P<rms>\S+)\n  Peak SNR = (?P<psnr>\S+)\n"
                     r"  Max error  = (?P<max>\S+)(?: @ \((?P<x>\d+), (?P<y>\d+), (?P<channel>[^)]+)\))?.*\n"
                     r"  (?P<warning>\d+) pixels \((?P<warning_pct>\S+)%\) over (?P<warn>\S+)\n"
                     r"  (?P<failing>\d+) pixels \((?P<failing_pct>\S+)%\) over (?P<fail>\S+)\n")


def idiff(folder: Path, argv: list[str]) -> tuple[int, str, str]:
    proc = subprocess.run([IDIFF, *argv], cwd=folder, capture_output=True, text=True, timeout=60)
    return proc.returncode, proc.stdout, proc.stderr


def ours(folder: Path, argv: list[str], capsys, monkeypatch) -> tuple[int, str, str]:
    monkeypatch.chdir(folder)
    code = main(["compare", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def numbers(stdout: str) -> dict[str, str] | None:
    """The numbers idiff prints, as it prints them."""
    m = NUMBERS.search(stdout)
    return m.groupdict() if m else None


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_same_exit_status_numbers_and_output_as_idiff(case, files, capsys, monkeypatch):
    argv, status, shows = CASES[case]
    code, out, err = idiff(files, argv)
    assert code == status, f"idiff itself gave {code}:\n{out}{err}"
    if shows:
        assert shows in out, f"the case does not show {shows!r}:\n{out}"
    our_code, our_out, our_err = ours(files, argv, capsys, monkeypatch)
    assert "Traceback" not in our_err
    assert (our_code, numbers(our_out)) == (code, numbers(out)), f"idiff:\n{out}\nours:\n{our_out}{our_err}"
    assert our_out == out
    if "-q" in argv:
        assert our_err == err


def _pixels(path: Path) -> tuple[str, tuple[str, ...], np.ndarray]:
    """A file's data type, channel names and values as stored."""
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), config)
    spec = inp.spec()
    pixels = np.asarray(inp.read_image(0, 0, 0, spec.nchannels, "float"))
    inp.close()
    return str(spec.format), tuple(spec.channelnames), pixels


@pytest.mark.parametrize(("options", "pair"), [
    (["-o", "d.png"], ("near.png", "a.png")),
    (["-abs", "-scale", "10", "-o", "d.exr"], ("near.png", "a.png")),
    (["-o", "d.tif"], ("small.png", "a.png")),
    (["-o", "d.exr"], ("rgb.png", "a.png")),
    (["-abs", "-o", "d.tif"], ("grey.png", "a.png")),
    (["-scale", "0.5", "-o", "d.exr"], ("f_nans.exr", "f.exr")),
], ids=["signed-png", "abs-scaled-exr", "size-tif", "channels-exr", "abs-channels-tif", "nans-exr"])
def test_difference_image_is_idiffs(options, pair, files, capsys, monkeypatch):
    name = options[-1]
    theirs, mine = files / "theirs", files / "mine"
    for folder in (theirs, mine):
        folder.mkdir(exist_ok=True)
    options = options[:-1]
    assert idiff(files, [*options, str(theirs / name), *pair])[0] == 2
    assert ours(files, [*options, str(mine / name), *pair], capsys, monkeypatch)[0] == 2
    (ft, nt, pt), (fm, nm, pm) = _pixels(theirs / name), _pixels(mine / name)
    assert (fm, nm) == (ft, nt)
    np.testing.assert_array_equal(pm, pt)


def test_nonzero_only_writes_no_difference_image_for_identical_files(files, capsys, monkeypatch):
    assert idiff(files, ["-od", "-o", "od_theirs.png", "a.png", "same.png"])[0] == 0
    assert ours(files, ["-od", "-o", "od_mine.png", "a.png", "same.png"], capsys, monkeypatch)[0] == 0
    assert not (files / "od_theirs.png").exists() and not (files / "od_mine.png").exists()
