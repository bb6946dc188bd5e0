"""`--image-encoder`: the flag reaches the policy, a run records it, and runs written before the
flag existed read as the separate RGB and depth CNNs they trained with."""

import dataclasses

from gesjax.experiment import TrainConfig, config_from_dict, policy_config, run_config_record


def test_the_flag_reaches_the_policy_and_the_run_records_it():
    rgbd = TrainConfig(image_encoder="rgbd", gru_size=32)
    assert policy_config(rgbd).image_encoder == "rgbd"
    assert run_config_record(rgbd)["image_encoder"] == "rgbd"
    # A checkpoint of the default names no image encoder, so records written before the flag
    # (which trained separate CNNs) still match the runs they belong to.
    separate = TrainConfig(gru_size=32)
    assert policy_config(separate).image_encoder == "separate"
    assert "image_encoder" not in run_config_record(separate)
    stored = {k: v for k, v in dataclasses.asdict(rgbd).items() if k != "image_encoder"}
    assert config_from_dict(stored).image_encoder == "separate"
    assert config_from_dict(dataclasses.asdict(rgbd)).image_encoder == "rgbd"
