"""Reporting of m2r compare: how gains read, which gains are reported."""


def test_gain_text_switches_to_an_error_ratio_past_minus_100_percent():
    from m2r_gym.evaluation.report import gain_text

    assert gain_text(0.123, 0.05, 0.2) == ("+12.3 %", "+5.0 … +20.0 %")
    assert gain_text(-0.5, -0.7, -0.3) == ("-50.0 %", "-70.0 … -30.0 %")
    # error ratio = 1 − gain: a gain of −99 is 100× the reference's error
    assert gain_text(-99.0, -199.0, -49.0) == ("100× the error", "50× … 200×")


def test_gain_pairs_compare_learned_methods_with_the_best_and_the_adaptive_controller():
    from m2r_gym.compare import gain_pairs

    methods = ("pd", "adaptive", "pd_paper", "residual_rl")
    assert gain_pairs(methods, "pd") == [("residual_rl", "pd"), ("residual_rl", "adaptive"), ("adaptive", "pd"),
                                         ("adaptive", "pd_paper")]  # fmt: skip
    assert gain_pairs(methods, "adaptive")[0] == ("residual_rl", "adaptive")
