"""kiln: textures baked by Vulkan compute kernels, from Python.

One function per kind, taking the kind's keys (those of a [bake.NAME] entry) as keyword
arguments and returning the result as a float32 numpy array (H, W, C) whose ``channels`` attribute
names its channels; the values are those the command line writes, bit for bit:

    >>> import kiln
    >>> n = kiln.noise(size=[96, 64], frequency=4, octaves=3, derivatives=True)
    >>> n.shape, n.channels
    ((64, 96, 3), ['Y', 'dYdu', 'dYdv'])
    >>> d = kiln.bump(n[..., 0], filter="central")   # image inputs: arrays or paths

Job files: ``kiln.bake(job)`` returns the report ``kiln bake --json`` prints, as a dict;
``kiln.plan(job)`` the tasks ``kiln plan --json`` lists; ``kiln.devices()`` the Vulkan devices.

Errors raise a subclass of kiln.Error, one per exit code of the command line (kiln.BadUsage,
kiln.IoError, kiln.InvalidInput, kiln.DeviceFailure, kiln.Unsupported), with its messages.

The device opens on the first call and stays open for the process (kiln.configure chooses it);
calls release the GIL while kiln works, and are taken one at a time.
"""

import inspect as _inspect
import json as _json
import keyword as _keyword
import os as _os
import threading as _threading

import numpy as _np

from . import _kiln

__version__ = _kiln.version


class Error(Exception):
    """A kiln error: its subclass says which exit code the command line returns for it.

    ``report`` is, for a bake that failed midway, the report of what it did (the dict
    ``kiln bake --json`` prints on failure); else None.
    """

    exit_code = None

    def __init__(self, message, report=None):
        super().__init__(message)
        self.report = _json.loads(report) if isinstance(report, str) else report


# One subclass per exit code, named and described by kiln's own table.
for _code, _name, _meaning in _kiln.exit_codes():
    _cls = type(_name, (Error,), {"exit_code": _code, "__doc__": f"Exit code {_code}: {_meaning}.",
                                  "__module__": __name__})
    globals()[_name] = _cls
    _kiln.error_classes[_code] = _cls


class Image(_np.ndarray):
    """A float32 array (H, W, C) with ``channels``, the names of its last axis."""

    def __array_finalize__(self, obj):
        self.channels = getattr(obj, "channels", None)


_lock = _threading.Lock()
_settings = {"device": "", "validation": False, "memory_budget": "", "threads": 0}
_open = None  # the session, opened on first use


def configure(device=None, validation=None, memory_budget=None, threads=None):
    """Choose the device for the calls that follow (closing the one open, if any).

    device: an index or a name substring from kiln.devices() (default: KILN_DEVICE, else the best
    usable device); validation: enable VK_LAYER_KHRONOS_validation and fail (kiln.DeviceFailure)
    on any message (default: KILN_VALIDATION); memory_budget: device memory kiln may use, e.g.
    "512MiB" (default: KILN_MEMORY_BUDGET, else the command line's default); threads: EXR
    encoding threads for kiln.bake (default 0: all cores). A None leaves a setting as it is.
    """
    global _open
    given = {"device": device, "validation": validation, "memory_budget": memory_budget, "threads": threads}
    with _lock:
        for key, value in given.items():
            if value is not None:
                _settings[key] = str(value) if key in ("device", "memory_budget") else type(_settings[key])(value)
        _open = None


def _session():
    global _open
    if _open is None:
        _open = _kiln.Session(_settings["device"], _settings["validation"], _settings["memory_budget"],
                              _settings["threads"])
    return _open


def _text(value):
    """A keyword argument's value as the command line spells it (so it parses to the same value)."""
    if isinstance(value, (bool, _np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, _np.integer)):
        return str(int(value))
    if isinstance(value, (float, _np.floating)):
        return repr(float(value))  # round-trip precision: the same double the CLI parses
    if isinstance(value, (str, _os.PathLike)):
        return _os.fspath(value)
    if isinstance(value, (list, tuple, _np.ndarray)):
        return ",".join(_text(v) for v in value)
    raise BadUsage(f"cannot pass {type(value).__name__} {value!r} as a kiln value")  # noqa: F821 (from the table)


def _call(kind, keys, kwargs):
    flags, arrays = [], {}
    for name, value in kwargs.items():
        if value is None:
            continue  # the key's default
        if keys.get(name, {}).get("type") == "input" and not isinstance(value, (str, _os.PathLike)):
            arrays[name] = _np.asarray(value)
        else:
            flags.append((name, _text(value)))
    with _lock:
        pixels, channels = _session().compute(kind, flags, arrays)
    image = pixels.view(Image)
    image.channels = channels
    return image


def _python_name(key):
    return key + "_" if _keyword.iskeyword(key) else key  # envmap's from: from_=


def _doc(kind):
    lines = [f"{kind['summary']}.", "",
             f"Takes the keys of a kind = \"{kind['kind']}\" job entry as keyword arguments (None or leaving",
             "one out gives its default) and returns a kiln.Image: a float32 array (H, W, C), the",
             "command line's values bit for bit, its channel names in .channels.", ""]
    if any(k["type"] == "input" for k in kind["keys"]):
        lines += ["Image inputs are numpy arrays (H, W) or (H, W, C): float32, float64, uint8 (read as",
                  "v / 255) or uint16 (v / 65535); or paths of image files.", ""]
    lines.append("Keys:")
    for k in kind["keys"]:
        units = f" [{k['units']}]" if k["units"] else ""
        default = f"; default {k['default']}" if k["default"] else ("; required" if k["required"] else "")
        lines.append(f"  {_python_name(k['name'])}: {k['help']}{units}; {k['allowed']}{default}")
    return "\n".join(lines)


def _kind_function(kind):
    keys = {k["name"]: k for k in kind["keys"]}
    positional = "input" in keys  # as the command line's INPUT: kiln.bump(height, ...)

    def bake_kind(*args, **kwargs):
        for name in [n for n in kwargs if n.endswith("_") and n[:-1] in keys]:
            kwargs[name[:-1]] = kwargs.pop(name)  # from_=: a key that is a Python keyword
        if len(args) > (1 if positional else 0):
            raise TypeError(f"{kind['kind']}() takes {'one image' if positional else 'no'} positional argument")
        if args:
            if "input" in kwargs:
                raise TypeError(f"{kind['kind']}() got the input twice (positional and input=)")
            kwargs["input"] = args[0]
        return _call(kind["kind"], keys, kwargs)

    params = []
    if positional:
        params.append(_inspect.Parameter("input", _inspect.Parameter.POSITIONAL_ONLY, default=None))
    params += [_inspect.Parameter(_python_name(name), _inspect.Parameter.KEYWORD_ONLY, default=k["default"] or None)
               for name, k in keys.items() if name != "input"]
    bake_kind.__signature__ = _inspect.Signature(params)
    bake_kind.__name__ = bake_kind.__qualname__ = kind["kind"]
    bake_kind.__doc__ = _doc(kind)
    bake_kind.__module__ = __name__
    return bake_kind


_KINDS = [k["kind"] for k in _kiln.kinds()]
for _kind in _kiln.kinds():
    globals()[_kind["kind"]] = _kind_function(_kind)


def _sets(set):
    if set is None:
        return []
    if isinstance(set, dict):
        return [f"{key}={_text(value)}" for key, value in set.items()]
    return [str(s) for s in set]


def bake(job, targets=(), set=None, output_dir=None, force=False, dry_run=False, shard=None, allow_outside=False):
    """Bake a job file, as `kiln bake JOB [TARGET...]` does; returns its --json report as a dict.

    targets: entries to bake (and what they need; default: every entry with an output);
    set: overrides, {"NAME.KEY": value} or ["NAME.KEY=VALUE", ...] (--set); output_dir: write
    outputs here instead of the job's output_dir (-o); force: rebake up-to-date outputs (-f);
    dry_run: bake nothing, report what would be baked and why (-n); shard: "I/N" or "auto"
    (--shard); allow_outside: allow outputs that leave the output folder (--allow-outside).
    A failed bake raises the kiln.Error of its exit code, its .report saying what was done.
    """
    with _lock:
        text = _session().bake(_os.fspath(job), [str(t) for t in targets], _sets(set),
                               None if output_dir is None else _os.fspath(output_dir), bool(force), bool(dry_run),
                               shard or "", bool(allow_outside))
    return _json.loads(text)


def plan(job, targets=(), set=None, output_dir=None, force=False, shard=None, allow_outside=False):
    """What a bake would do, as `kiln plan --json` lists it: {"tasks": [...]} with each task's name,
    kind, action, reason, recipe hash, shard, inputs, files and outputs. Bakes nothing; takes
    bake()'s arguments."""
    with _lock:
        text = _session().plan(_os.fspath(job), [str(t) for t in targets], _sets(set),
                               None if output_dir is None else _os.fspath(output_dir), bool(force), shard or "",
                               bool(allow_outside))
    return _json.loads(text)


def devices():
    """Every Vulkan device, as `kiln devices --json` lists them: name, type, driver, limits, whether
    it is usable (and why not), and which one is the default."""
    return _json.loads(_kiln.devices_json())


__all__ = ["Error", "Image", "configure", "bake", "plan", "devices"] + [c[1] for c in _kiln.exit_codes()] + _KINDS
