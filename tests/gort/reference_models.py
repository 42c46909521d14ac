"""The command models of the real LVM actors, for the commands lvmgort sends, written by hand
from their click declarations (lvmguider 0.8.2a1, lvmtan 0.3.11a0, lvmcam 1.1.4a1 on basecam,
lvmpwi 0.0.43a0) in the shape click's to_info_dict gives. docs/lvmgort.md part (c) cites them.
"""


def _type(kind, **extra):
    return dict({"param_type": kind}, **extra)


def arg(name, kind="Float", required=True, default=None, nargs=1, **type_extra):
    return {"name": name, "param_type_name": "argument", "opts": [name.upper()],
            "secondary_opts": [], "type": _type(kind, **type_extra), "required": required,
            "nargs": nargs, "multiple": False, "default": default}


def opt(opts, name, kind="Float", default=None, nargs=1, is_flag=False, flag_value=None,
        secondary=(), **type_extra):
    p = {"name": name, "param_type_name": "option", "opts": list(opts),
         "secondary_opts": list(secondary), "type": _type(kind, **type_extra), "required": False,
         "nargs": nargs, "multiple": False, "default": default, "is_flag": is_flag}
    if is_flag:
        p["flag_value"] = (not default) if flag_value is None else flag_value
    return p


def flag(opts, name, default=False, secondary=()):
    return opt(opts, name, "Bool", default=default, is_flag=True, secondary=secondary)


def cmd(name, *params):
    return {"name": name, "params": [flag(["--help"], "help")] + list(params)}



def copt(opts, name, choices, default=None, case_sensitive=True):
    return opt(opts, name, "Choice", default=default, choices=list(choices),
               case_sensitive=case_sensitive)


def carg(name, choices, required=True):
    return arg(name, "Choice", required=required, choices=list(choices), case_sensitive=True)


LVMGUIDER = {c["name"]: c for c in [
    cmd("guide", arg("ra"), arg("dec"), arg("pa", required=False, default=0.0),
        opt(["--exposure-time", "-t"], "exposure_time", default=5),
        opt(["--reference-pixel"], "reference_pixel", "Tuple", nargs=2,
            types=[_type("Float"), _type("Float")]),
        opt(["--guide-tolerance"], "guide_tolerance"),
        flag(["--apply-corrections"], "apply_corrections", default=True,
             secondary=["--no-apply-corrections"]),
        flag(["--one"], "one"),
        opt(["--sleep"], "sleep")),
    cmd("stop", flag(["--soft"], "soft")),
    cmd("status"),
    cmd("version"),
    cmd("expose", opt(["-t", "--exposure-time"], "exposure_time", default=5),
        opt(["-f", "--flavour"], "flavour", "String", default="object"),
        flag(["--loop"], "loop")),
    cmd("focus", copt(["-m", "--fit-method"], "fit_method", ["parabola", "spline"],
                      default="spline", case_sensitive=False),
        opt(["-g", "--guess"], "guess"),
        opt(["-s", "--step-size"], "step_size", default=0.2),
        opt(["-n", "--steps"], "steps", default=7),
        opt(["-t", "--exposure-time"], "exposure_time", default=10)),
    cmd("adjust-focus", arg("focus_value", required=False),
        flag(["--relative"], "relative"), flag(["--reference"], "reference")),
    cmd("focus-info"),
    cmd("set-pixel", arg("pixel_x"), arg("pixel_z")),
    cmd("reset-pixel"),
    cmd("corrections", carg("mode", ["enable", "disable"])),
]}

_TAN_UNIT = arg("unit", "String", required=False, default="")
_TAN = [cmd("status"), cmd("isReachable"), cmd("isMoving"), cmd("isAtHome"), cmd("stop"),
        cmd("getPosition"),
        cmd("moveAbsolute", arg("position"), _TAN_UNIT),
        cmd("moveRelative", arg("position"), _TAN_UNIT),
        cmd("moveToHome", _TAN_UNIT)]
LVMTAN = {c["name"]: c for c in _TAN}
LVMTAN_KM = dict(LVMTAN, **{c["name"]: c for c in [
    cmd("slewStart", arg("ra"), arg("dec"),
        opt(["--offset_angle"], "offset_angle", default=0.0),
        opt(["--seg_time"], "seg_time", "Int"),
        opt(["--seg_min_num"], "seg_min_num", "Int"),
        opt(["--degNCP"], "degNCP", default=0.0)),
    cmd("slewStop")]})

LVMCAM = {c["name"]: c for c in [
    cmd("expose", arg("camera_names", "String", required=False, nargs=-1),
        arg("exptime", required=False),
        opt(["--object"], "image_type", "String", default=True, is_flag=True,
            flag_value="object"),
        opt(["--flat"], "image_type", "String", default=False, is_flag=True, flag_value="flat"),
        opt(["--dark"], "image_type", "String", default=False, is_flag=True, flag_value="dark"),
        opt(["--bias"], "image_type", "String", default=False, is_flag=True, flag_value="bias"),
        opt(["--filename", "-f"], "filename", "String"),
        opt(["-n", "--num"], "num", "Int"),
        opt(["--stack", "-s"], "stack", "Int", default=1),
        opt(["-c", "--count"], "count", "Int", default=1),
        flag(["--no-postprocess"], "no_postprocess")),
    cmd("status", arg("cameras", "String", required=False, nargs=-1)),
    cmd("reconnect"),
]}

LVMPWI = {c["name"]: c for c in [
    cmd("status"), cmd("findHome"), cmd("park"), cmd("stop"),
    cmd("setConnected", arg("enable", "Bool")),
    cmd("setEnabled", arg("enable", "Bool"), opt(["--axis0"], "axis0", "Bool", default=True),
        opt(["--axis1"], "axis1", "Bool", default=True)),
    cmd("setTracking", arg("enable", "Bool")),
    cmd("gotoRaDecJ2000", arg("ra_h"), arg("deg_d")),
    cmd("gotoAltAzJ2000", arg("alt_d"), arg("az_d")),
    cmd("modelAddPoint", arg("ra_j2000_hours"), arg("dec_j2000_degs")),
    cmd("modelDisablePoint", arg("points", "Int", required=False, nargs=-1)),
    cmd("offset", *[opt(["--%s" % n], n, default=float("nan"))
                    for n in ("ra_add_arcsec", "dec_add_arcsec", "axis0_add_arcsec",
                              "axis1_add_arcsec")],
        opt(["--axis_error"], "axis_error", default=0.4),
        opt(["--timeout"], "timeout")),
]}
