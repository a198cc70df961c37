"""The Python module against the command line (the same values, bit for bit, read back by a small
EXR reader written here), against numpy references, and for its errors, help and reports.

Run by ctest (tests/CMakeLists.txt) with PYTHONPATH=BUILD/python, KILN_EXE=the built kiln and
KILN_VALIDATION=1, so that any validation-layer message fails the call that caused it.
"""

import json
import os
import pathlib
import re
import signal
import struct
import subprocess
import threading
import warnings

import numpy as np
import pytest

import kiln

KILN = os.environ.get("KILN_EXE", "kiln")


def run_cli(*args, cwd=None, check=True):
    r = subprocess.run([KILN, *map(str, args)], cwd=cwd, capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"kiln {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}")
    return r


def read_exr(path):
    """An uncompressed scanline EXR (kiln's float default; compression = "none" for half) as
    (array (H, W, C) float32, channel names in the file's order), by OpenEXR's file layout: magic,
    version, header attributes up to an empty name, the line offset table, then per line its y,
    its byte count and each channel's row."""
    data = open(path, "rb").read()
    assert data[:4] == b"\x76\x2f\x31\x01", "not an EXR file"
    pos, attrs = 8, {}
    while data[pos] != 0:
        name_end = data.index(b"\0", pos)
        type_end = data.index(b"\0", name_end + 1)
        name, kind = data[pos:name_end].decode(), data[name_end + 1:type_end].decode()
        (size,) = struct.unpack_from("<i", data, type_end + 1)
        attrs[name] = (kind, data[type_end + 5:type_end + 5 + size])
        pos = type_end + 5 + size
    pos += 1
    assert attrs["compression"][1] == b"\0", "this reader reads uncompressed files only"
    xmin, ymin, xmax, ymax = struct.unpack("<4i", attrs["dataWindow"][1])
    w, h = xmax - xmin + 1, ymax - ymin + 1
    channels, raw, at = [], attrs["channels"][1], 0
    while raw[at] != 0:
        end = raw.index(b"\0", at)
        (pixel_type,) = struct.unpack_from("<i", raw, end + 1)
        channels.append((raw[at:end].decode(), {1: np.float16, 2: np.float32}[pixel_type]))
        at = end + 1 + 16
    pos += 8 * h  # the offset table: lines are stored in order
    out = np.empty((h, w, len(channels)), np.float32)
    for _ in range(h):
        y, _size = struct.unpack_from("<ii", data, pos)
        pos += 8
        for c, (_, dtype) in enumerate(channels):
            row = np.frombuffer(data, dtype, w, pos)
            out[y - ymin, :, c] = row
            pos += row.nbytes
    return out, [name for name, _ in channels]


def write_exr(path, image, names):
    """An uncompressed float scanline EXR of `image` (H, W, C), channels `names` in sorted order."""
    h, w, _ = image.shape
    def attr(name, kind, payload):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(payload)) + payload
    chlist = b"".join(n.encode() + b"\0" + struct.pack("<iB3xii", 2, 0, 1, 1) for n in names) + b"\0"
    header = (b"\x76\x2f\x31\x01" + struct.pack("<i", 2) + attr("channels", "chlist", chlist)
              + attr("compression", "compression", b"\0")
              + attr("dataWindow", "box2i", struct.pack("<4i", 0, 0, w - 1, h - 1))
              + attr("displayWindow", "box2i", struct.pack("<4i", 0, 0, w - 1, h - 1))
              + attr("lineOrder", "lineOrder", b"\0") + attr("pixelAspectRatio", "float", struct.pack("<f", 1))
              + attr("screenWindowCenter", "v2f", struct.pack("<2f", 0, 0))
              + attr("screenWindowWidth", "float", struct.pack("<f", 1)) + b"\0")
    line_bytes = 8 + 4 * w * len(names)
    table = b"".join(struct.pack("<Q", len(header) + 8 * h + y * line_bytes) for y in range(h))
    lines = b"".join(struct.pack("<ii", y, line_bytes - 8) + image[y].T.astype("<f4").tobytes() for y in range(h))
    open(path, "wb").write(header + table + lines)


def as_file_order(image, names):
    """kiln's channels reordered as an EXR file stores them (sorted by name)."""
    return image[..., [image.channels.index(n) for n in names]]


def test_noise_equals_the_cli_bit_for_bit(tmp_path):
    keys = dict(size=[96, 64], frequency=4, octaves=3, derivatives=True, origin=[0.25, -3])
    image = kiln.noise(**keys)
    assert image.dtype == np.float32 and image.shape == (64, 96, 3)
    assert image.channels == ["Y", "dYdu", "dYdv"]
    run_cli("noise", "--size", "96,64", "--frequency", 4, "--octaves", 3, "--derivatives", "--origin", "0.25,-3",
            "-o", tmp_path / "n.exr")
    file, names = read_exr(tmp_path / "n.exr")
    assert sorted(names) == sorted(image.channels)
    np.testing.assert_array_equal(as_file_order(image, names), file)  # bit for bit: no tolerance


def test_a_float_keeps_every_bit_on_its_way_to_the_cli_parser(tmp_path):
    # 0.1 and float32(0.3) are not short decimals in binary: repr() keeps each double exact.
    image = kiln.noise(size=32, frequency=np.float32(0.3) * 10, lacunarity=2.1, gain=0.1, octaves=2)
    run_cli("noise", "--size", 32, "--frequency", repr(float(np.float32(0.3) * 10)), "--lacunarity", 2.1,
            "--gain", 0.1, "--octaves", 2, "-o", tmp_path / "n.exr")
    file, names = read_exr(tmp_path / "n.exr")
    np.testing.assert_array_equal(as_file_order(image, names), file)


def test_half_outputs_are_rounded_as_the_cli_stores_them(tmp_path):
    image = kiln.noise(size=48, frequency=3, format="half")
    run_cli("noise", "--size", 48, "--frequency", 3, "--format", "half", "--compression", "none",
            "-o", tmp_path / "h.exr")
    file, names = read_exr(tmp_path / "h.exr")
    np.testing.assert_array_equal(as_file_order(image, names), file)
    assert np.array_equal(image, image.astype(np.float16).astype(np.float32))  # every value a half


def test_cellular_and_warped_noise_equal_the_cli(tmp_path):
    for keys, flags in [
        (dict(basis="cellular", cellular="f2-f1", size=40, frequency=5),
         ["--basis", "cellular", "--cellular", "f2-f1", "--size", 40, "--frequency", 5]),
        (dict(warp_amplitude=0.5, size=40, frequency=3, derivatives=True),
         ["--warp_amplitude", 0.5, "--size", 40, "--frequency", 3, "--derivatives"]),
    ]:
        image = kiln.noise(**keys)
        run_cli("noise", *flags, "-o", tmp_path / "c.exr")
        file, names = read_exr(tmp_path / "c.exr")
        np.testing.assert_array_equal(as_file_order(image, names), file)


def test_bump_of_an_array_is_the_central_difference_in_double():
    rng = np.random.default_rng(1)
    height = rng.random((32, 48))  # float64: kiln reads it as float32, as an EXR of it would hold
    d = kiln.bump(height, filter="central")
    assert d.channels == ["dDdu", "dDdv"]
    h = height.astype(np.float32).astype(np.float64)
    H, W = h.shape
    # tile_size 1: u spans the width, so a texel is 1/W and the central difference is (h+ - h-) W / 2;
    # the default wrap is periodic.
    du = (np.roll(h, -1, 1) - np.roll(h, 1, 1)) * W / 2
    dv = (np.roll(h, -1, 0) - np.roll(h, 1, 0)) * H / 2
    # float32 arithmetic on values below 1: each difference is within 2^-23, times W / 2 = 24
    # (2.9e-6), plus the result's own rounding (|d| < 25: 1.5e-6).
    np.testing.assert_allclose(d[..., 0], du, rtol=0, atol=5e-6)
    np.testing.assert_allclose(d[..., 1], dv, rtol=0, atol=5e-6)


def test_bump_of_an_array_equals_the_cli_bump_of_the_same_file(tmp_path):
    run_cli("noise", "--size", 64, "--frequency", 4, "--octaves", 2, "-o", tmp_path / "h.exr")
    height, _ = read_exr(tmp_path / "h.exr")
    strided = np.ascontiguousarray(height[..., 0].T).T  # a column-major view: strides are honoured
    from_array = kiln.bump(strided, filter="sobel", height_scale=0.25)
    from_path = kiln.bump(tmp_path / "h.exr", filter="sobel", height_scale=0.25)
    run_cli("bump", tmp_path / "h.exr", "--filter", "sobel", "--height_scale", 0.25, "-o", tmp_path / "d.exr")
    file, names = read_exr(tmp_path / "d.exr")
    np.testing.assert_array_equal(as_file_order(from_array, names), file)
    np.testing.assert_array_equal(from_path, from_array)


def test_image_inputs_choose_channels_and_layers_by_keyword(tmp_path):
    # The schema's selection keys are keywords: each choice reads what an array of that channel
    # alone reads, bit for bit; a kiln.Image is read by its channels' names; a name the input lacks
    # is kiln.InvalidInput, naming the keyword and the channels there are.
    rng = np.random.default_rng(3)
    render = rng.uniform(0.25, 0.75, (16, 32, 5)).astype(np.float32)
    write_exr(tmp_path / "render.exr", render, ["R", "Z", "diffuse.B", "diffuse.G", "diffuse.R"])
    path = tmp_path / "render.exr"
    # diffuse read as R, G, B: channel 2 is diffuse.B
    np.testing.assert_array_equal(kiln.bump(path, input_layer="diffuse", channel=2), kiln.bump(render[..., 2]))
    np.testing.assert_array_equal(kiln.bump(path, input_channels=["Z"]), kiln.bump(render[..., 1]))
    np.testing.assert_array_equal(kiln.bump(path), kiln.bump(render[..., 0]))  # unlayered R and Z: R first
    noise = kiln.noise(size=[32, 16], derivatives=True)
    np.testing.assert_array_equal(kiln.bump(noise, input_channels=["dYdv"]), kiln.bump(np.asarray(noise)[..., 2]))
    with pytest.raises(kiln.InvalidInput, match=r'input_layer=difuse: .*render.exr has no layer "difuse"'):
        kiln.bump(path, input_layer="difuse")
    with pytest.raises(kiln.InvalidInput, match=r'has no channel "dYdw"; its channels are Y, dYdu, dYdv'):
        kiln.bump(noise, input_channels=["dYdw"])
    # As a job file takes them: a part by a name or a whole index, not a float or a boolean.
    for wrong in (1.5, True):
        with pytest.raises(kiln.BadUsage, match=r"input_part=.*: must be a name or an index"):
            kiln.bump(path, input_part=wrong)
    with pytest.raises(kiln.BadUsage, match=r"input_channels=.*: must be names"):
        kiln.bump(path, input_channels=[True])
    assert "input_channels" in kiln.envmap.__doc__ and "rd" in kiln.__all__
    assert str(_signature_default(kiln.rd, "init_layer")) == "None"


def _signature_default(function, name):
    import inspect
    return inspect.signature(function).parameters[name].default


def write_png(path, levels):
    """A greyscale PNG of `levels` (H, W), uint8 or uint16, by the PNG specification: the signature,
    IHDR (width, height, bit depth, colour type 0), one zlib-compressed IDAT of unfiltered rows
    (filter byte 0, samples big-endian), IEND; each chunk with its CRC-32."""
    import zlib
    h, w = levels.shape
    rows = b"".join(b"\0" + levels[y].astype(levels.dtype.newbyteorder(">")).tobytes() for y in range(h))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    header = struct.pack(">IIBBBBB", w, h, 8 * levels.dtype.itemsize, 0, 0, 0, 0)
    open(path, "wb").write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows))
                           + chunk(b"IEND", b""))


def test_integer_arrays_read_as_image_files_of_that_type_do(tmp_path):
    # Every uint16 and uint8 value, as an array and as the same PNG, reads as v / max (the
    # correctly rounded quotient) bit for bit: one conversion for both. A plane's displaced
    # position Z is the height itself (height_scale 1, mid_level 0). Before, the file went
    # through OpenImageIO's v * (1 / max), an ulp away for 512 of the 65536 uint16 values and 126
    # of the 256 uint8 ones.
    for levels in (np.arange(65536, dtype=np.uint16).reshape(256, 256), np.arange(256, dtype=np.uint8).reshape(16, 16)):
        png = tmp_path / f"levels{levels.dtype.itemsize}.png"
        write_png(png, levels)
        want = levels.astype(np.float32) / np.float32(np.iinfo(levels.dtype).max)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", kiln.KilnWarning)  # 8-bit heights: coarse, and said so
            from_array = kiln.bump(levels, map="position", height_scale=1, mid_level=0)
            from_file = kiln.bump(png, map="position", height_scale=1, mid_level=0)
        np.testing.assert_array_equal(from_array[..., 2], want)
        np.testing.assert_array_equal(from_file, from_array)
    levels = np.arange(256, dtype=np.uint8).reshape(16, 16)
    with pytest.warns(kiln.KilnWarning, match="uint8"):  # as a PNG of 8 bits warns
        a = kiln.bump(levels, filter="central")
    b = kiln.bump(levels.astype(np.float32) / np.float32(255), filter="central")
    np.testing.assert_array_equal(a, b)


def test_each_exit_code_has_its_error_class(tmp_path):
    with pytest.raises(kiln.BadUsage) as e:
        kiln.noise(frequency=-1)
    assert e.value.exit_code == 1 and "frequency=-1: must be" in str(e.value)  # as Python spells it
    with pytest.raises(kiln.BadUsage, match="frekuency=1: unknown keyword .did you mean 'frequency'"):
        kiln.noise(frekuency=1)
    with pytest.raises(kiln.IoError, match="no such file"):
        kiln.bump(tmp_path / "missing.exr")
    bad = np.zeros((8, 8), np.float32)
    bad[2, 3] = np.nan
    with pytest.raises(kiln.InvalidInput, match=r"texel \(3, 2\)"):
        kiln.bump(bad)
    with pytest.raises(kiln.BadUsage, match="1 to 4 channels"):
        kiln.bump(np.zeros((4, 4, 5), np.float32))
    assert issubclass(kiln.Unsupported, kiln.Error) and kiln.Unsupported.exit_code == 5
    assert kiln.DeviceFailure.exit_code == 4
    # The classes are the command line's exit codes: each documented in its --help.
    footer = run_cli("--help").stdout
    for cls in (kiln.BadUsage, kiln.IoError, kiln.InvalidInput, kiln.DeviceFailure, kiln.Unsupported):
        assert f"{cls.exit_code} " in footer and cls.__doc__.startswith(f"Exit code {cls.exit_code}:")


def test_errors_name_python_keywords_not_command_line_flags(tmp_path):
    job = write_job(tmp_path, JOB)
    cases = [
        (kiln.IoError, lambda: kiln.bump(tmp_path / "missing.exr"), "input=: no such file "),
        (kiln.IoError, lambda: kiln.envmap(tmp_path / "f_{face}.exr"), "input=: no such file "),
        (kiln.BadUsage, lambda: kiln.bump(), "bump() needs an input (its first argument): a height map"),
        (kiln.BadUsage, lambda: kiln.rd(model="linear", dt=1), "dt=1: exceeds the explicit Euler stability limit"),
        (kiln.BadUsage, lambda: kiln.rd(model="linear"), "dt=1 (the default): exceeds"),
        (kiln.BadUsage, lambda: kiln.bake(job, set=["height.octaves"]), 'set="height.octaves": expected NAME.KEY=VALUE'),
        (kiln.BadUsage, lambda: kiln.bake(job, set={"height.octaves": 99}), 'set["height.octaves"]=99: must be'),
        (kiln.BadUsage, lambda: kiln.bake(job, shard="3/2"), "shard=3/2: expected I/N"),
        (kiln.BadUsage, lambda: kiln.bake(job, set={"height.output": "../up.exr"}), "pass allow_outside=True"),
        (kiln.BadUsage, lambda: kiln.bake(job, set={"job.output_dir": "x"}), "use output_dir=DIR"),
    ]
    for cls, call, message in cases:
        with pytest.raises(cls) as e:
            call()
        assert message in str(e.value)
        assert "--" not in str(e.value), str(e.value)


def test_over_the_budget_is_unsupported_and_a_missing_device_a_device_failure():
    try:
        kiln.configure(memory_budget="1MiB")
        with pytest.raises(kiln.Unsupported, match="budget"):
            kiln.noise(size=2048)
        with pytest.raises(kiln.DeviceFailure, match="no such device"):
            kiln.configure(device="no such device")  # refused at once, and nothing changed
        with pytest.raises(kiln.Unsupported, match="budget"):
            kiln.noise(size=2048)
    finally:
        kiln.configure(device="", memory_budget="")
    assert kiln.noise(size=8).shape == (8, 8, 1)


def write_job(folder, text):
    job = folder / "job.toml"
    job.write_text(text)
    return job


JOB = """
[job]
output_dir = "out"

[bake.height]
kind = "noise"
size = 64
frequency = 4
output = "height.exr"

[bake.slopes]
kind = "bump"
input = "height"
filter = "central"
output = "slopes.exr"
"""


def without_timings(report):
    drop = {"wall_ms", "gpu_ms", "compute_ms", "encode_ms", "wait_ms", "encode_wait_ms"}
    if isinstance(report, dict):
        return {k: without_timings(v) for k, v in report.items() if k not in drop}
    if isinstance(report, list):
        return [without_timings(v) for v in report]
    return report


def test_bake_returns_the_clis_json_report(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    report = kiln.bake(write_job(a, JOB))
    assert [t["status"] for t in report["tasks"]] == ["baked", "baked"]
    cli = json.loads(run_cli("bake", write_job(b, JOB), "--json").stdout)
    strip = lambda r: json.loads(json.dumps(without_timings(r)).replace(str(a), "").replace(str(b), ""))
    assert strip(report) == strip(cli)
    for name in ("height.exr", "slopes.exr"):
        assert (a / "out" / name).read_bytes() == (b / "out" / name).read_bytes()
    again = kiln.bake(a / "job.toml")
    assert [t["action"] for t in again["tasks"]] == ["up to date", "up to date"]
    changed = kiln.bake(a / "job.toml", set={"height.frequency": 5}, dry_run=True)
    assert changed["dry_run"] and [t["status"] for t in changed["tasks"]] == ["would bake", "would bake"]
    assert "frequency" in changed["tasks"][0]["reason"]


def test_plan_equals_kiln_plan_json(tmp_path):
    job = write_job(tmp_path, JOB)
    assert kiln.plan(job, targets=["slopes"]) == json.loads(run_cli("plan", job, "slopes", "--json").stdout)


def test_a_failed_bake_raises_its_exit_codes_class_with_the_report(tmp_path):
    job = write_job(tmp_path, JOB + '\n[bake.broken]\nkind = "bump"\ninput = "nothing.exr"\noutput = "b.exr"\n')
    with pytest.raises(kiln.IoError, match=r"job.toml:\d+:\d+: error: bake.broken.input: no such file") as e:
        kiln.bake(job)
    assert e.value.report is None  # refused while planning: nothing was baked
    heights = np.zeros((16, 16, 1), np.float32)
    heights[5, 9] = np.nan  # found only while baking, after bake.height and bake.slopes are done
    write_exr(tmp_path / "nan.exr", heights, ["Y"])
    job = write_job(tmp_path, JOB + '\n[bake.broken]\nkind = "bump"\ninput = "nan.exr"\noutput = "b.exr"\n')
    with pytest.raises(kiln.InvalidInput, match=r"nan.exr: texel \(9, 5\) of channel Y is NaN") as e:
        kiln.bake(job)
    statuses = {t["name"]: t["status"] for t in e.value.report["tasks"]}
    assert statuses == {"height": "baked", "slopes": "baked", "broken": "failed"}
    assert e.value.report["tasks"][2]["exit_code"] == 3
    assert not (tmp_path / "out" / "b.exr").exists()


def test_help_lists_every_key_the_cli_lists():
    for kind in ("noise", "bump", "envmap", "rd", "ibl", "preview"):
        fn = getattr(kiln, kind)
        text = run_cli(kind, "--help").stdout
        flags = set(re.findall(r"^\s+--(?:\[no-\])?([a-z_0-9-]+)", text, re.M))
        flags -= set(re.findall(r"^\s+--([a-z_0-9]+) \S+\s+no longer used", text, re.M))  # retired
        flags -= {"output", "force", "help", "preview", "preview_size", "device", "validation", "memory_budget",
                  "json", "quiet", "verbose", "progress", "threads", "no", "cache"}
        flags -= {"export", "export_bits", "compression"}  # how files are written: kind functions write none
        flags = {f for f in flags if "-" not in f}
        documented = set(re.findall(r"^  ([a-z_0-9]+): ", fn.__doc__, re.M))
        documented = {d.rstrip("_") for d in documented}
        assert flags <= documented, f"{kind}: {sorted(flags - documented)} missing from help"
    doc = kiln.noise.__doc__
    assert "octaves:" in doc and "integer 1..32" in doc and "default 1" in doc
    params = kiln.noise.__signature__.parameters  # what help() and editors show
    assert params["frequency"].default == 4.0 and params["size"].default == 512  # Python values, not text
    assert params["tileable"].default is False and params["octaves"].kind.name == "KEYWORD_ONLY"


def test_a_python_keyword_key_takes_a_trailing_underscore():
    env = kiln.noise(size=[64, 32], frequency=2)
    a = kiln.envmap(np.repeat(env, 3, axis=2), from_="latlong", to="sphere", size=32)
    b = kiln.envmap(np.repeat(env, 3, axis=2), **{"from": "latlong"}, to="sphere", size=32)
    np.testing.assert_array_equal(a, b)


COURTYARD = os.path.join(os.path.dirname(__file__), "..", "..", "samples", "courtyard.exr")
# Where each GL face lies in a horizontal cross, in faces (docs/CONVENTIONS.md): +X -X +Y -Y +Z -Z.
HCROSS = [(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1)]


def test_six_stacked_faces_kiln_returned_are_read_back_as_faces():
    # A faces result is six faces stacked (N x 6N) in kiln's GL orientation, declared by its
    # .layout, so passing it back reads it so. Back to a lat-long it equals the cross's round trip
    # bit for bit (tolerance 0): every layout places the same face texels (the kernel takes a
    # texel's direction from its place within its face) and a cube is sampled face by face
    # whatever its layout. Read as OpenEXR's N x 6N cube (what kiln did before), it was 71-75 % off.
    f = kiln.envmap(COURTYARD, layout="faces", size=64)
    assert f.shape == (384, 64, 3) and f.layout == "faces"
    via_cross = kiln.envmap(kiln.envmap(COURTYARD, layout="hcross", size=64), to="latlong", size=256)
    np.testing.assert_array_equal(kiln.envmap(f, to="latlong", size=256), via_cross)
    np.testing.assert_array_equal(kiln.envmap(f * 1, to="latlong", size=256), via_cross)  # arithmetic keeps it
    plain = np.asarray(f)  # a plain array says nothing: the key says what it is
    np.testing.assert_array_equal(kiln.envmap(plain, input_layout="faces", to="latlong", size=256), via_cross)
    for undeclared in (plain, f[::-1], f.copy()):  # N x 6N is two layouts: never guessed for an array
        assert getattr(undeclared, "layout", None) is None
        with pytest.raises(kiln.BadUsage, match=r'input_layout="auto" \(the default\): .* is 64x384, which is either '
                                                 r"six faces stacked .* or OpenEXR's cube"):
            kiln.envmap(undeclared, to="latlong")
    # ibl's cubes are stacks too: its irradiance laid out as a cross is its faces placed there
    # (one bilinear tap at each texel's own centre: the neighbours' weights are the rounding of
    # the centre's coordinates, below 1e-6 of a texel).
    irradiance = kiln.ibl(COURTYARD, map="irradiance", size=16)
    assert irradiance.shape == (96, 16, 3) and irradiance.layout == "faces"
    want = np.zeros((48, 64, 3), np.float32)
    for face, (x, y) in enumerate(HCROSS):
        want[16 * y:16 * y + 16, 16 * x:16 * x + 16] = irradiance[16 * face:16 * face + 16]
    np.testing.assert_allclose(kiln.envmap(irradiance, layout="hcross"), want, rtol=1e-6, atol=0)
    import pickle
    assert pickle.loads(pickle.dumps(f)).layout == "faces"


def test_the_gil_is_released_while_kiln_works():
    counted, done = [0], threading.Event()

    def bake():
        kiln.noise(size=1024, octaves=8)
        done.set()

    worker = threading.Thread(target=bake)
    worker.start()
    while not done.is_set():
        counted[0] += 1  # runs only while the worker does not hold the GIL
    worker.join()
    assert counted[0] > 1000


def test_devices_lists_the_default_device():
    devices = kiln.devices()
    assert sum(d["default"] for d in devices) == 1
    assert devices == json.loads(run_cli("devices", "--json").stdout)


def test_ctrl_c_stops_a_bake_before_its_next_task_and_keeps_what_finished(tmp_path):
    entries = "".join(f'\n[bake.n{i}]\nkind = "noise"\nsize = 384\noctaves = 8\nfrequency = {i + 2}\n'
                      f'output = "n{i}.exr"\n' for i in range(12))
    job = write_job(tmp_path, '[job]\noutput_dir = "out"\n' + entries)
    out = tmp_path / "out"

    def interrupt_after_the_first_output():
        while not (out / "n0.exr").exists():
            threading.Event().wait(0.005)
        signal.raise_signal(signal.SIGINT)  # as Ctrl-C: Python's handler, then KeyboardInterrupt

    timer = threading.Thread(target=interrupt_after_the_first_output)
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        kiln.bake(job)
    timer.join()
    written = sorted(p.name for p in out.iterdir() if p.name != ".kiln_log")  # the records of what was written
    assert 1 <= len(written) < 12 and all(re.fullmatch(r"n\d+\.exr", n) for n in written), written  # no temporaries
    for name in written:
        read_exr(out / name)  # each whole
    again = kiln.bake(job)  # the session still works, and bakes what the interrupt left
    assert sum(t["status"] == "baked" for t in again["tasks"]) == 12 - len(written)


def test_a_foreign_byte_order_is_this_machines_values():
    a = np.linspace(0, 1, 64, dtype=np.float32).reshape(8, 8)
    np.testing.assert_array_equal(kiln.bump(a.astype(">f4")), kiln.bump(a))
    levels = np.arange(64, dtype=np.uint16).reshape(8, 8) * 1000
    np.testing.assert_array_equal(kiln.bump(levels.astype(">u2")), kiln.bump(levels))


def test_configure_refuses_what_cannot_work_and_keeps_what_worked():
    before = kiln.noise(size=8)
    for bad, error in [(dict(threads=100000), kiln.BadUsage), (dict(threads="many"), kiln.BadUsage),
                       (dict(memory_budget="lots"), kiln.BadUsage), (dict(validation="maybe"), kiln.BadUsage),
                       (dict(device=-1), kiln.BadUsage), (dict(device="no such device"), kiln.DeviceFailure)]:
        with pytest.raises(error):
            kiln.configure(**bad)
    np.testing.assert_array_equal(kiln.noise(size=8), before)  # the session still works


def test_keys_that_write_files_are_refused_not_ignored():
    for key in ("output", "export", "compression", "kind"):
        with pytest.raises(TypeError, match=f"{key}= is for job files"):
            kiln.noise(size=8, **{key: "x"})
    with pytest.raises(TypeError, match="cannot pass set"):
        kiln.noise(size={8})
    assert kiln.noise(size=16.0).shape == (16, 16, 1)  # an integral float for an integer key


def test_channel_names_stay_only_where_they_still_name_the_last_axis():
    n = kiln.noise(size=[8, 4], derivatives=True)
    assert n[1:3].channels == n.channels and (n * 2).channels == n.channels
    for other in (n[..., 1], n[..., :2], n.sum(axis=2), np.transpose(n, (2, 0, 1))):
        assert getattr(other, "channels", None) is None
    assert isinstance(n.mean(), np.floating)
    import pickle
    assert pickle.loads(pickle.dumps(n)).channels == n.channels


def test_warnings_are_python_warnings():
    with pytest.warns(kiln.KilnWarning, match="stores heights as uint8"):
        kiln.bump(np.zeros((8, 8), np.uint8))


def test_ctrl_c_stops_one_long_call():
    threading.Timer(0.5, lambda: signal.raise_signal(signal.SIGINT)).start()
    with pytest.raises(KeyboardInterrupt):
        kiln.rd(size=256, steps=200000)  # minutes of work: stopped between its steps
    assert kiln.noise(size=8).shape == (8, 8, 1)


def test_bake_takes_one_target_as_a_string(tmp_path):
    job = write_job(tmp_path, JOB)
    report = kiln.bake(job, targets="height", set="height.octaves=2")
    assert [t["status"] for t in report["tasks"]] == ["baked", "skipped"]
    with pytest.raises(TypeError, match="shard"):
        kiln.bake(job, shard=1)


def test_shard_auto_takes_its_count_as_the_cli_does(tmp_path, monkeypatch):
    job = write_job(tmp_path, JOB)
    monkeypatch.setenv("JOB_COMPLETION_INDEX", "1")  # a Kubernetes Indexed Job: the index alone
    cli = json.loads(run_cli("plan", job, "--json", "--shard", "auto", "--shard-count", "2").stdout)
    assert kiln.plan(job, shard="auto", shard_count=2) == cli
    baked = kiln.bake(job, shard="auto", shard_count=2, dry_run=True)
    assert [(t["name"], t["action"]) for t in baked["tasks"]] == [(t["name"], t["action"]) for t in cli["tasks"]]
    assert "other shard" in [t["action"] for t in cli["tasks"]]
    with pytest.raises(kiln.BadUsage, match="shard_count=0"):
        kiln.plan(job, shard="auto", shard_count=0)


def test_bake_through_a_shared_cache(tmp_path):
    job = write_job(tmp_path, JOB)
    first = kiln.bake(job, cache=tmp_path / "cache")
    second = kiln.bake(job, output_dir=tmp_path / "elsewhere", cache=tmp_path / "cache")
    assert [t["cache"] for t in first["tasks"]] == ["miss", "miss"]
    assert [t["cache"] for t in second["tasks"]] == ["hit", "hit"]
    for name in ("height.exr", "slopes.exr"):
        assert (tmp_path / "out" / name).read_bytes() == (tmp_path / "elsewhere" / name).read_bytes()


def test_bake_through_a_remote_cache(tmp_path):
    """A remote level served by Python's own http.server (HTTP/1.0 replies, another server than
    the C++ tests'): what one first level put there, another takes, with the same bytes."""
    import hashlib
    import http.server

    objects = {}

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            body = objects.get(self.path)
            self.send_response(200 if body is not None else 404)
            self.send_header("Content-Length", str(len(body or b"")))
            self.end_headers()
            self.wfile.write(body or b"")

        def do_HEAD(self):
            self.send_response(200 if self.path in objects else 404)
            self.send_header("Content-Length", "0")
            self.end_headers()

        def do_PUT(self):
            objects[self.path] = self.rfile.read(int(self.headers["Content-Length"]))
            self.send_response(200)
            self.send_header("Content-Length", "0")
            self.end_headers()

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/kiln"
        job = write_job(tmp_path, JOB)
        first = kiln.bake(job, cache=[tmp_path / "one", url])
        assert [t["cache"] for t in first["tasks"]] == ["miss", "miss"]
        blobs = {p: b for p, b in objects.items() if p.startswith("/kiln/cas/")}
        assert blobs and all(hashlib.sha256(b).hexdigest() == p[len("/kiln/cas/"):] for p, b in blobs.items())
        second = kiln.bake(job, output_dir=tmp_path / "elsewhere", cache=(url, tmp_path / "two"))
        assert [t["cache"] for t in second["tasks"]] == ["hit", "hit"]
        for name in ("height.exr", "slopes.exr"):
            assert (tmp_path / "out" / name).read_bytes() == (tmp_path / "elsewhere" / name).read_bytes()
    finally:
        server.shutdown()
    with pytest.raises(TypeError, match="a folder, an http:// URL"):
        kiln.bake(job, cache=3)
    with pytest.raises(TypeError) as refused:  # its message never holds the value: it may hold a password
        kiln.bake(job, cache=["http://ci:s3cret@127.0.0.1:9/k", None])
    assert "s3cret" not in str(refused.value)
    with pytest.raises(kiln.BadUsage, match="a NUL byte in it") as refused:
        kiln.bake(job, cache="http://ci:s3cret@h/k\x00x")
    assert "s3cret" not in str(refused.value)


def test_bake_through_a_remote_cache_over_https(tmp_path):
    """The same over TLS (Python's ssl module serving a test certificate): refused with a warning
    until the server's certificate is trusted (cache_ca=, or SSL_CERT_FILE), then hits."""
    import http.server
    import ssl

    objects = {}
    tls = pathlib.Path(__file__).parent / "tls"

    class Handler(http.server.BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"  # connections kept, as a real server keeps them

        def reply(self, status, body=b""):
            self.send_response(status)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            if self.command != "HEAD":
                self.wfile.write(body)

        def do_GET(self):
            body = objects.get(self.path)
            self.reply(200 if body is not None else 404, body or b"")

        def do_HEAD(self):
            self.reply(200 if self.path in objects else 404)

        def do_PUT(self):
            objects[self.path] = self.rfile.read(int(self.headers["Content-Length"]))
            self.reply(200)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    context.load_cert_chain(tls / "server.crt", tls / "server.key")
    server.socket = context.wrap_socket(server.socket, server_side=True)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        url = f"https://localhost:{server.server_address[1]}/kiln"
        job = write_job(tmp_path, JOB)
        # Refused by the system's authorities, or (a machine without ca-certificates) for want of any.
        with pytest.warns(kiln.KilnWarning, match="SSL certificate problem|error setting certificate file"):
            untrusted = kiln.bake(job, output_dir=tmp_path / "a", cache=[tmp_path / "one", url])
        assert untrusted["cache_warnings"] and not objects
        first = kiln.bake(job, output_dir=tmp_path / "b", cache=[tmp_path / "two", url], cache_ca=tls / "server.crt")
        assert [t["cache"] for t in first["tasks"]] == ["miss", "miss"] and first["cache_warnings"] == []
        second = kiln.bake(job, output_dir=tmp_path / "c", cache=[tmp_path / "three", url],
                           cache_ca=tls / "server.crt")
        assert [t.get("cache_level") for t in second["tasks"]] == ["remote", "remote"]
        for name in ("height.exr", "slopes.exr"):
            assert (tmp_path / "b" / name).read_bytes() == (tmp_path / "c" / name).read_bytes()
        with pytest.raises(kiln.IoError, match="cache_ca=.*: no such file"):
            kiln.bake(job, cache=[tmp_path / "four", url], cache_ca=tmp_path / "none.pem")
        with pytest.raises(kiln.BadUsage, match="cache_timeout=soon"):
            kiln.bake(job, cache=[tmp_path / "four", url], cache_timeout="soon")
    finally:
        server.shutdown()


def test_a_forked_child_opens_a_device_of_its_own(tmp_path):
    before = kiln.noise(size=16, octaves=2)  # the parent's device is open
    pid = os.fork()
    if pid == 0:  # the child: its own device, the same values; it never closes the parent's
        code = 0
        try:
            if not np.array_equal(kiln.noise(size=16, octaves=2), before):
                code = 3
        except BaseException:
            code = 4
        os._exit(code)
    import time
    deadline = time.monotonic() + 60  # the parent's device used in the child hangs it: fail, not hang
    while (done := os.waitpid(pid, os.WNOHANG))[0] == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    if done[0] == 0:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        pytest.fail("the forked child hung using the parent's device")
    assert os.waitstatus_to_exitcode(done[1]) == 0
    assert np.array_equal(kiln.noise(size=16, octaves=2), before)  # the parent's still works


def test_configure_checks_the_validation_layer_at_once(monkeypatch):
    monkeypatch.setenv("VK_LAYER_PATH", "/nonexistent")  # no layers found
    with pytest.raises(kiln.DeviceFailure, match="is not installed"):
        kiln.configure(validation=True)
    monkeypatch.undo()
    kiln.configure(validation=True)  # the layer found again
    kiln.configure(validation=False)  # as it was (KILN_VALIDATION, as ctest sets it, still holds)
