"""unclick_rules against hand-written click command models (run: python3 -m unittest)."""
import unittest

from reference_models import LVMCAM, LVMGUIDER, LVMPWI, LVMTAN, LVMTAN_KM, arg, cmd, flag, opt
from unclick_rules import UnclickError, build, valid_name

GUIDE = LVMGUIDER["guide"]


class Arguments(unittest.TestCase):
    def test_positional_then_keywords_and_always_written(self):
        self.assertEqual(build(GUIDE, 150.0, -30.0), "guide 150.0 -30.0")
        self.assertEqual(build(GUIDE, ra=150.0, dec=-30.0, pa=0.0), "guide 150.0 -30.0 0.0")

    def test_missing_and_too_many(self):
        with self.assertRaisesRegex(UnclickError, "Missing value for argument 'dec'"):
            build(GUIDE, ra=1.0)
        with self.assertRaisesRegex(UnclickError, "More arguments"):
            build(LVMTAN["moveToHome"], "DEG", 1)

    def test_none_argument_refused(self):
        with self.assertRaisesRegex(UnclickError, "'None' cannot be used"):
            build(GUIDE, 1.0, None)

    def test_bool_argument_is_0_or_1(self):
        self.assertEqual(build(LVMPWI["setConnected"], True), "setConnected 1")
        self.assertEqual(build(LVMPWI["setTracking"], enable=False), "setTracking 0")

    def test_string_argument_is_json_quoted(self):
        self.assertEqual(build(LVMTAN["moveAbsolute"], 40.0, "DT"), 'moveAbsolute 40.0 "DT"')

    def test_nargs_minus_one(self):
        self.assertEqual(build(LVMPWI["modelDisablePoint"], 11), "modelDisablePoint 11")
        self.assertEqual(build(LVMPWI["modelDisablePoint"], [1, 2]), "modelDisablePoint 1 2")


class Options(unittest.TestCase):
    def test_options_before_arguments_and_defaults_omitted(self):
        self.assertEqual(build(GUIDE, ra=1.5, dec=-2.0, exposure_time=5.0, guide_tolerance=3),
                         "guide --guide-tolerance 3 1.5 -2.0")
        self.assertEqual(build(GUIDE, 1.5, 2.0, exposure_time=8, sleep=None),
                         "guide --exposure-time 8 1.5 2.0")

    def test_tuple_keeps_its_flag(self):
        self.assertEqual(build(GUIDE, 1.0, 2.0, reference_pixel=(2500.0, 1000.0)),
                         "guide --reference-pixel 2500.0 1000.0 1.0 2.0")
        with self.assertRaisesRegex(UnclickError, "must be a tuple of len 2"):
            build(GUIDE, 1.0, 2.0, reference_pixel=(1.0,))

    def test_float_nargs_2_loses_its_flag(self):
        model = cmd("guide", arg("ra"), opt(["--reference-pixel"], "reference_pixel", nargs=2))
        self.assertEqual(build(model, 1.0, reference_pixel=[3.0, 4.0]), "guide 3.0 4.0 1.0")
        with self.assertRaisesRegex(UnclickError, "Invalid number"):
            build(model, 1.0, reference_pixel=[3.0])

    def test_bool_flags(self):
        self.assertEqual(build(GUIDE, 1.0, 2.0, one=True, apply_corrections=False),
                         "guide --no-apply-corrections --one 1.0 2.0")
        self.assertEqual(build(GUIDE, 1.0, 2.0, one=False, apply_corrections=True), "guide 1.0 2.0")

    def test_non_flag_bool_option_refused(self):
        with self.assertRaisesRegex(UnclickError, "non-flag option 'axis0'"):
            build(LVMPWI["setEnabled"], True, axis0=False)
        with self.assertRaisesRegex(UnclickError, "non-flag"):
            build(LVMPWI["setEnabled"], True, axis0=True)

    def test_string_flag_values(self):
        expose = LVMCAM["expose"]
        self.assertEqual(build(expose, exptime=5.0, object=True), "expose 5.0")
        self.assertEqual(build(expose, exptime=5.0, dark=True), "expose --dark 5.0")
        self.assertEqual(build(expose, exptime=5.0, image_type="bias"), "expose --bias 5.0")
        model = cmd("expose", opt(["--object"], "image_type", "String", default="object",
                                  is_flag=True, flag_value="object"))
        self.assertEqual(build(model, object=True), "expose --object")

    def test_string_option_quoted_and_none_omitted(self):
        self.assertEqual(build(LVMGUIDER["expose"], flavour="dark"), 'expose -f "dark"')
        self.assertEqual(build(LVMGUIDER["focus"], guess=None, step_size=0.2, steps=7,
                               exposure_time=5.0), "focus -t 5.0")

    def test_unknown_keyword(self):
        with self.assertRaisesRegex(UnclickError, "Keyword argument 'step' is invalid"):
            build(LVMGUIDER["focus"], step=0.5)


class Types(unittest.TestCase):
    def test_choice_is_exact_whatever_case_sensitive_says(self):
        model = cmd("moveAbsolute", arg("pos"),
                    arg("unit", "Choice", required=False, choices=["DEG", "STEPS"],
                        case_sensitive=False))
        self.assertEqual(build(model, 90, "DEG"), "moveAbsolute 90 DEG")
        with self.assertRaisesRegex(UnclickError, "not one the allowed choices"):
            build(model, 90, "deg")
        self.assertEqual(build(LVMGUIDER["corrections"], mode="disable"), "corrections disable")

    def test_numbers(self):
        model = cmd("x", opt(["--n"], "n", "Int"), opt(["--f"], "f"), opt(["--s"], "s", "String"))
        self.assertEqual(build(model, n=True, f=3), "x --n True --f 3")
        with self.assertRaisesRegex(UnclickError, "does not match type 'int'"):
            build(model, n=1.5)
        with self.assertRaisesRegex(UnclickError, "does not match type 'string'"):
            build(model, s=3)
        self.assertEqual(build(LVMPWI["offset"], ra_add_arcsec=float("nan")),
                         "offset --ra_add_arcsec nan")

    def test_unknown_type_judged_by_value(self):
        model = cmd("x", opt(["--r"], "r", "IntRange"))
        self.assertEqual(build(model, r=4), "x --r 4")
        self.assertEqual(build(model, r="a"), 'x --r "a"')

    def test_km_slew_start_and_names(self):
        self.assertEqual(build(LVMTAN_KM["slewStart"], 10.0, -30.0, seg_time=1, seg_min_num=3,
                               offset_angle=0.0), "slewStart --seg_time 1 --seg_min_num 3 10.0 -30.0")
        self.assertEqual(valid_name("focus-info"), "focus_info")
        self.assertEqual(valid_name("get-command-model"), "get_command_model")

    def test_flag_helper_defaults(self):
        self.assertEqual(flag(["--x"], "x")["flag_value"], True)


if __name__ == "__main__":
    unittest.main()
