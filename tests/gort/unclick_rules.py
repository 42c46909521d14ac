"""How lvmgort turns a Python call into a CLU command string (docs/lvmgort.md, part (a)).

lvmgort (gort/remote.py) calls unclick 0.1.0's build_command_string(model, *args, **kwargs)
with one command's entry of the actor's `get-command-model` reply (click's to_info_dict). This
module re-states those rules, quirks included, so a test can build the exact strings lvmgort
sends without installing it. The rules, in order:

- Arguments (param_type_name "argument") take the positional values in model order, then
  keyword values by name; a missing required argument is an error, a missing optional one is
  skipped. Arguments are always written, even when equal to their default, after all options.
- Options are visited in model order. One absent from kwargs is skipped, unless it is required
  (error) or a flag whose string flag_value is itself a keyword (basecam's `--dark` answers to
  dark=True). Keywords naming nothing are an error (KeyError).
- Type check before anything is sent: None always passes; String needs str (bool allowed when
  the flag_value is a string); Bool needs bool; Int needs int (bool passes: it is an int);
  Float needs float or int; Tuple needs a list/tuple of len(types), each item checked with its
  type; Choice needs `value in choices`, exactly (case_sensitive is ignored, so "deg" is refused
  against DEG); other types are judged by the value's own Python type. Lists are checked item by
  item against nargs (-1: any length).
- Rendering: None -> nothing (an error for an argument). String items are JSON-quoted
  ("DT" -> "\"DT\""), Int/Float/Choice use str(). A list/tuple value of a String/Int/Float/Choice
  parameter is written as its bare items WITHOUT the option name and without the default check
  (a Float nargs=2 option loses its flag). An option equal to its default is omitted. A Bool
  argument is written 0/1; a Bool option must be a flag (else error): omitted when equal to its
  default, else its first opt, or for --x/--no-x the first secondary opt when False. A
  String/Int/... flag is written as its opt when the value equals its flag_value (str) or
  differs from its default (bool). A Tuple is "OPT a b" with str() items, never omitted.
- The string is "NAME OPTIONS ARGUMENTS", single spaces, stripped.
"""

import json


class UnclickError(Exception):
    """The call cannot be turned into a command string (unclick raises before sending)."""


def _kind(param):
    return param["type"]["param_type"].lower()


def _python_type(value):
    for t in (bool, int, float, str):
        if isinstance(value, t):
            return t
    raise UnclickError("click type not supported for value %r" % (value,))


def check(value, param):
    """unclick's _check_type: raises UnclickError when `value` does not fit `param`."""
    if value is None:
        return
    kind, name = _kind(param), param["name"]
    if kind == "tuple":
        types = param["type"]["types"]
        if not isinstance(value, (list, tuple)) or len(value) != len(types):
            raise UnclickError("Value for parameter %r must be a tuple of len %d." %
                               (name, len(types)))
        for item, item_type in zip(value, types):
            check(item, dict(param, nargs=1, type=item_type))
        return
    if kind == "choice":
        if value not in param["type"]["choices"]:
            raise UnclickError("Value %s is not one the allowed choices %s." %
                               (value, param["type"]["choices"]))
        return
    if kind == "string" and isinstance(param.get("flag_value"), str) and isinstance(value, bool):
        return
    wanted = {"string": str, "bool": bool, "int": int, "float": (float, int)}.get(kind)
    if wanted is None:
        wanted = _python_type(value)
    items = list(value) if isinstance(value, (list, tuple)) else [value]
    if param["nargs"] != -1 and len(items) != param["nargs"]:
        raise UnclickError("Invalid number of arguments for parameter %r." % name)
    for item in items:
        if not isinstance(item, wanted):
            raise UnclickError("Value %r does not match type %r for parameter %r." %
                               (item, kind, name))


def render(value, param):
    """unclick's parse_value: the text for one parameter ("" for nothing)."""
    is_arg = param["param_type_name"] == "argument"
    opt = param["opts"][0]
    if value is None:
        if is_arg:
            raise UnclickError("'None' cannot be used as value for argument %r." % param["name"])
        return ""
    kind = _kind(param)
    if kind not in ("string", "int", "float", "choice", "bool", "tuple"):
        kind = {bool: "bool", int: "int", float: "float", str: "string"}[_python_type(value)]
    if kind == "bool":
        if is_arg:
            return str(int(value))
        if not param.get("is_flag"):
            raise UnclickError("Cannot process non-flag option %r of type bool." % param["name"])
        if value == param.get("default"):
            return ""
        if param.get("secondary_opts"):
            return opt if value is True else param["secondary_opts"][0]
        return opt
    if kind == "tuple":
        text = " ".join(str(v) for v in value)
        return text if is_arg else "%s %s" % (opt, text)
    if param.get("is_flag"):
        if isinstance(value, str):
            return opt if value == param.get("flag_value") else ""
        if isinstance(value, bool):
            return opt if value != param.get("default") else ""
        return ""
    to_text = json.dumps if kind == "string" else str
    if isinstance(value, (list, tuple)):
        return " ".join(to_text(v) for v in value)
    if not is_arg and value == param.get("default"):
        return ""
    return to_text(value) if is_arg else "%s %s" % (opt, to_text(value))


def build(command_model, *args, **kwargs):
    """The command string lvmgort sends for `actor.commands.NAME(*args, **kwargs)`."""
    params = command_model["params"]
    arguments = [p for p in params if p["param_type_name"] == "argument"]
    if len(args) > len(arguments):
        raise UnclickError("More arguments provided than expected.")
    used, arg_text = set(), []
    for i, param in enumerate(arguments):
        if i < len(args):
            value = args[i]
        elif param["name"] in kwargs:
            value = kwargs[param["name"]]
            used.add(param["name"])
        elif param["required"]:
            raise UnclickError("Missing value for argument %r." % param["name"])
        else:
            continue
        check(value, param)
        arg_text.append(render(value, param))
    arg_names = {p["name"] for p in arguments}
    opt_text = []
    for param in params:
        key = param["name"]
        if key in arg_names:
            continue
        if key not in kwargs:
            flag_value = param.get("flag_value")
            if param["required"]:
                raise UnclickError("Parameter %r is required." % key)
            if not (isinstance(flag_value, str) and flag_value in kwargs):
                continue
            key = flag_value
        check(kwargs[key], param)
        text = render(kwargs[key], param)
        if text:
            opt_text.append(text)
        used.add(key)
    unknown = [k for k in kwargs if k not in used]
    if unknown:
        raise UnclickError("Keyword argument %r is invalid." % unknown[0])
    return " ".join([command_model["name"]] + opt_text + arg_text).strip()


def valid_name(command_name):
    """gort's attribute name for a command: focus-info -> focus_info."""
    import re
    return re.sub(r"\W|^(?=\d)", "_", command_name)
