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
import sys as _sys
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


class KilnWarning(UserWarning):
    """What kiln warns of (a retired key, a height map too coarse to differentiate well)."""


_kiln.warning_class = KilnWarning


class Image(_np.ndarray):
    """A float32 array (H, W, C) with ``channels``, the names of its last axis, and ``layout``.

    Slices that keep the last axis whole keep the names; anything else (a channel alone, a
    transpose, a reduction) is a plain array without them.

    ``layout`` is, for a cube map kiln returned, its layout as the key input_layout names it
    ("faces": six faces stacked +X -X +Y -Y +Z -Z, each in kiln's GL orientation), so that passing
    the array back as an input reads it so; else None. It stays only while the texels do: through
    elementwise arithmetic and whole views, not through slices, flips, copies or reductions.
    """

    def __array_finalize__(self, obj):
        self._channels = getattr(obj, "_channels", None)
        # A view of the same texels (the same buffer, shape and strides) is the same cube; any other
        # array made from it (a slice, a flip, a copy, np.roll) is not known to be.
        same = (isinstance(obj, _np.ndarray) and self.shape == obj.shape and self.strides == obj.strides
                and self.__array_interface__["data"][0] == obj.__array_interface__["data"][0])
        self._layout = getattr(obj, "_layout", None) if same else None

    @property
    def channels(self):
        names = self._channels
        return names if names is not None and self.ndim == 3 and self.shape[-1] == len(names) else None

    @channels.setter
    def channels(self, names):
        self._channels = None if names is None else list(names)

    @property
    def layout(self):
        return self._layout

    def __array_wrap__(self, array, context=None, return_scalar=False):
        if array.ndim == 3 and self.channels is not None and array.shape[-1] == len(self.channels):
            result = array.view(Image)  # an elementwise result: the same channels
            result.channels = self.channels
            if context is not None and array.shape == self.shape:  # a ufunc's: texel by texel, the same cube
                result._layout = self._layout
            return result
        plain = array.view(_np.ndarray)  # a reduction or another shape: no names
        return plain[()] if plain.ndim == 0 else plain

    def __reduce__(self):
        constructor, args, state = super().__reduce__()
        return constructor, args, (state, self.channels, self._layout)

    def __setstate__(self, state):
        array_state, self.channels, self._layout = state if len(state) == 3 else (*state, None)
        super().__setstate__(array_state)


_lock = _threading.Lock()
_settings = {"device": "", "validation": False, "memory_budget": "", "threads": 0}
_open = None  # the session, opened on first use


def _after_fork_in_child():
    # A forked child shares the parent's device handles (a GPU's memory is the parent's): it opens
    # a device of its own at its first call, and never touches, or closes, the parent's.
    global _open, _lock
    _lock = _threading.Lock()  # another thread may have held it at the fork
    if _open is not None:
        _open.abandon()
        _open = None


if hasattr(_os, "register_at_fork"):
    _os.register_at_fork(after_in_child=_after_fork_in_child)


def _flag(name, value):
    """A boolean setting as the command line reads one: true/false, 1/0, yes/no, on/off."""
    if isinstance(value, (bool, _np.bool_)):
        return bool(value)
    words = {"true": True, "1": True, "yes": True, "on": True, "false": False, "0": False, "no": False, "off": False}
    if isinstance(value, (str, int)) and str(value).lower() in words:
        return words[str(value).lower()]
    raise BadUsage(f"{name}={value!r}: expected True or False")  # noqa: F821 (BadUsage: from the table above)


def configure(device=None, validation=None, memory_budget=None, threads=None):
    """Choose the device for the calls that follow, and check it now (closing the one open).

    device: an index or a name substring from kiln.devices() (default "": KILN_DEVICE, else the
    best usable device); validation: enable VK_LAYER_KHRONOS_validation and fail
    (kiln.DeviceFailure) on any message it reports (default: KILN_VALIDATION); memory_budget:
    device memory kiln may use, "512MiB", "8GiB" or bytes (default "": KILN_MEMORY_BUDGET, else
    4 GiB or half the device's memory); threads: threads for encoding EXR files in kiln.bake,
    0..1024 (default 0: all cores). None leaves a setting as it is. A setting that cannot work
    raises here (kiln.BadUsage, kiln.DeviceFailure) and changes nothing.
    """
    global _open
    new = dict(_settings)
    if device is not None:
        if isinstance(device, bool) or not isinstance(device, (str, int)) or (isinstance(device, int) and device < 0):
            raise BadUsage(f"device={device!r}: an index from kiln.devices() or a name substring")  # noqa: F821
        new["device"] = str(device)
    if validation is not None:
        new["validation"] = _flag("validation", validation)
    if memory_budget is not None:
        new["memory_budget"] = str(memory_budget)
        if new["memory_budget"]:
            _kiln.parse_bytes("memory_budget=", new["memory_budget"])
    if threads is not None:
        if isinstance(threads, bool) or not isinstance(threads, (int, _np.integer)) or not 0 <= threads <= 1024:
            raise BadUsage(f"threads={threads!r}: an integer 0..1024 (0: all cores)")  # noqa: F821
        new["threads"] = int(threads)
    with _lock:
        session = _kiln.Session(new["device"], new["validation"], new["memory_budget"], new["threads"])
        session.device()  # finds the device (without opening it): a bad one raises now
        _settings.update(new)
        _open = session


def _session():
    global _open
    if _open is None:
        _open = _kiln.Session(_settings["device"], _settings["validation"], _settings["memory_budget"],
                              _settings["threads"])
    return _open


def _text(value, key=None):
    """A value as the command line spells it (so it parses to the same value)."""
    kind = key.get("type") if key is not None else None
    if kind in ("name_or_index", "names") and (isinstance(value, (bool, _np.bool_)) or (
            isinstance(value, (float, _np.floating)) and not (kind == "name_or_index" and float(value).is_integer()))):
        what = "a name or an index" if kind == "name_or_index" else "names"
        raise BadUsage(f"{key['name']}={value!r}: must be {what}, as in a job file (got a "  # noqa: F821
                       f"{'boolean' if isinstance(value, (bool, _np.bool_)) else 'float'})")
    if isinstance(value, (bool, _np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, _np.integer)):
        return str(int(value))
    if isinstance(value, (float, _np.floating)):
        if key is not None and key.get("type") in ("int", "size", "word_or_int", "name_or_index") and float(value).is_integer():
            return str(int(value))  # 16.0 for an integer key is 16
        return repr(float(value))  # round-trip precision: the same double the CLI parses
    if isinstance(value, (str, _os.PathLike, bytes)):
        return _os.fsdecode(value)
    if isinstance(value, (list, tuple, _np.ndarray)) and not isinstance(value, Image):
        return ",".join(_text(v, key) for v in value)
    raise TypeError(f"cannot pass {type(value).__name__} {value!r} as a kiln value (a number, bool, string, path or "
                    "a list of them)")


# Keys of a job entry that say how files are written: a kind function returns the image instead.
_FILE_KEYS = ("kind", "output", "export", "export_bits", "compression")


def _call(kind, keys, kwargs):
    flags, arrays, channels = [], {}, {}
    given = kwargs.get("input")
    if isinstance(given, Image) and given.layout is not None and "input_layout" in keys \
            and kwargs.get("input_layout") is None:
        kwargs = dict(kwargs, input_layout=given.layout)  # a cube kiln returned: read as what it is
    for name, value in kwargs.items():
        if name in _FILE_KEYS:
            raise TypeError(f"{kind}() returns the image and writes no file: {name}= is for job files "
                            "(kiln.bake) and the command line")
        if value is None:
            continue  # the key's default
        key = keys.get(name)
        if key is not None and key["type"] == "input" and not isinstance(value, (str, _os.PathLike, bytes)):
            array = _np.asarray(value)
            if array.dtype.byteorder not in ("=", "|") and array.dtype.byteorder != \
                    {"little": "<", "big": ">"}[_sys.byteorder]:
                array = array.astype(array.dtype.newbyteorder("="))  # another byte order: this machine's
            arrays[name] = array
            if isinstance(value, Image) and value.channels is not None:
                channels[name] = value.channels  # read by their names (input_channels=["dYdu"])
        else:
            flags.append((name, _text(value, key)))
    with _lock:
        pixels, names, layout = _session().compute(kind, flags, arrays, channels)
    image = pixels.view(Image)
    image.channels = names
    image._layout = layout or None
    return image


def _python_name(key):
    return key + "_" if _keyword.iskeyword(key) else key  # envmap's from: from_=


def _default(key):
    """A key's default as a Python value, for signatures: 512, 4.0, False, "fbm", [1.0, 1.0]."""
    text, kind = key["default"], key["type"]
    if not text:
        return None
    if kind == "bool":
        return text == "true"
    try:
        if kind in ("int", "size", "word_or_int"):
            values = [int(v) for v in text.split(",")]
        elif kind in ("number", "vector"):
            values = [float(v) for v in text.split(",")]
        else:
            return text
    except ValueError:
        return text
    return values[0] if len(values) == 1 else values


def _doc(kind):
    lines = [f"{kind['summary']}.", "",
             f"Takes the keys of a kind = \"{kind['kind']}\" job entry as keyword arguments (None or leaving",
             "one out gives its default) and returns a kiln.Image: a float32 array (H, W, C), the",
             "command line's values bit for bit, its channel names in .channels.", ""]
    if any(k["type"] == "input" for k in kind["keys"]):
        lines += ["Image inputs are numpy arrays (H, W) or (H, W, C): float32, float64, uint8 (read as",
                  "v / 255) or uint16 (v / 65535); or paths of image files. Each input's _channels,",
                  "_layer, _part and _view keywords choose what of it is read (a kiln.Image by its",
                  "channels' names).", ""]
    lines.append("Keys:")
    for k in kind["keys"]:
        if k["name"] in _FILE_KEYS:
            continue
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
        required = keys["input"]["required"]
        params.append(_inspect.Parameter("input", _inspect.Parameter.POSITIONAL_OR_KEYWORD,
                                         default=_inspect.Parameter.empty if required else None))
    params += [_inspect.Parameter(_python_name(name), _inspect.Parameter.KEYWORD_ONLY, default=_default(k))
               for name, k in keys.items() if name != "input" and name not in _FILE_KEYS]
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
    if isinstance(set, str):
        return [set]
    if isinstance(set, dict):
        for key, value in set.items():
            if isinstance(value, _np.ndarray) and value.ndim > 1:
                raise TypeError(f"set={{{key!r}: array}}: an image goes to a kind function (kiln.bump(array)); "
                                "set= takes values")
        return [f"{key}={_text(value)}" for key, value in set.items() if value is not None]
    return [str(s) for s in set]


def _targets(targets):
    if targets is None:
        return []
    return [targets] if isinstance(targets, str) else [str(t) for t in targets]


def _shard_count(count):
    if count is None:
        return 0
    if isinstance(count, bool) or not isinstance(count, (int, _np.integer)) or not 1 <= count <= 1048576:
        raise BadUsage(f"shard_count={count!r}: an integer 1..1048576")  # noqa: F821
    return int(count)


def _shard(shard):
    if shard is None:
        return ""
    if not isinstance(shard, str):
        raise TypeError(f"shard={shard!r}: \"I/N\" (counting from 0, as \"0/4\") or \"auto\"")
    return shard


def _caches(cache):
    if cache is None or cache is False:
        return []
    if isinstance(cache, (str, bytes, _os.PathLike)):
        return [_os.fsdecode(cache)]
    if isinstance(cache, (list, tuple)) and all(isinstance(c, (str, bytes, _os.PathLike)) for c in cache):
        return [_os.fsdecode(c) for c in cache]
    # The value is not echoed: it may hold a password.
    raise TypeError(f"cache: a folder, an http:// URL, or a list of one of each (got a {type(cache).__name__})")


def bake(job, targets=(), set=None, output_dir=None, force=False, dry_run=False, shard=None, allow_outside=False,
         cache=None, cache_max_size=None, shard_count=None, cache_timeout=None, cache_ca=None):
    """Bake a job file, as `kiln bake JOB [TARGET...]` does; returns its --json report as a dict.

    targets: entries to bake (and what they need; default: every entry with an output);
    set: overrides, {"NAME.KEY": value} or ["NAME.KEY=VALUE", ...] (--set); output_dir: write
    outputs here instead of the job's output_dir (-o); force: rebake up-to-date outputs (-f);
    dry_run: bake nothing, report what would be baked and why (-n); shard: "I/N" or "auto"
    (--shard); shard_count: the count for shard="auto" where the engine does not say it (a
    Kubernetes Indexed Job's completions; --shard-count); allow_outside: allow outputs that leave the output folder (--allow-outside);
    cache: a shared cache folder, an http[s]://HOST:PORT/PREFIX remote cache, or a list of one of
    each (--cache; default KILN_CACHE; False: none, --no-cache): outputs baked before, anywhere,
    are copied from it, and what is baked is stored; cache_max_size: the folder's bound, "2GiB"
    (--cache-max-size; default KILN_CACHE_MAX_SIZE, else 10GiB); cache_timeout: the longest
    wait for the server, seconds or "500ms" (--cache-timeout; default KILN_CACHE_TIMEOUT, else
    10 s); cache_ca: a PEM file of the certificates an https:// server is checked against
    (--cache-ca; default SSL_CERT_FILE, else the system's).
    A failed bake raises the kiln.Error of its exit code, its .report saying what was done.
    Ctrl-C stops it at its next task or band, raising KeyboardInterrupt (with no report); what
    finished stays, whole.
    """
    with _lock:
        text = _session().bake(_os.fsdecode(job), _targets(targets), _sets(set),
                               None if output_dir is None else _os.fsdecode(output_dir), bool(force), bool(dry_run),
                               _shard(shard), _shard_count(shard_count), bool(allow_outside), _caches(cache),
                               "" if cache_max_size is None else str(cache_max_size), cache is False,
                               "" if cache_timeout is None else str(cache_timeout),
                               "" if cache_ca is None else _os.fsdecode(cache_ca))
    return _json.loads(text)


def plan(job, targets=(), set=None, output_dir=None, force=False, shard=None, allow_outside=False, shard_count=None):
    """What a bake would do, as `kiln plan --json` lists it: {"tasks": [...]} with each task's name,
    kind, action, reason, recipe hash, shard, inputs, files and outputs. Bakes nothing; takes
    bake()'s job, targets, set, output_dir, force, shard, shard_count and allow_outside."""
    with _lock:
        text = _session().plan(_os.fsdecode(job), _targets(targets), _sets(set),
                               None if output_dir is None else _os.fsdecode(output_dir), bool(force), _shard(shard),
                               _shard_count(shard_count), bool(allow_outside))
    return _json.loads(text)


def devices():
    """Every Vulkan device, as `kiln devices --json` lists them: name, type, driver, limits, whether
    it is usable (and why not), and which one is the default."""
    return _json.loads(_kiln.devices_json())


__all__ = ["Error", "KilnWarning", "Image", "configure", "bake", "plan", "devices"] + [c[1] for c in _kiln.exit_codes()] + _KINDS
