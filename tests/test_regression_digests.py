"""Regression: fixed seeds give the same trajectories, bit for bit.

Each scenario below runs with its preset's seed, and the SHA-256 of its recording (every
data variable of ``simulate(..., metrics=False)``: positions, velocities, active flags,
counters, batteries, fault estimates, when each drone left) must equal the stored digest.
The scenarios cover every stage of the step: wind and gusts, faults with each estimator,
batteries, crash mode, lossy and SINR links under each MAC, a periodic box, 3-D, moving
targets, the classic mode and the threaded refresh of a large swarm.

The digests change only with an intended change of the numbers (a new model, a fixed bug,
another draw order); a refactoring must leave them alone. When the numbers change on
purpose, regenerate them with ``python tests/test_regression_digests.py`` and say why in
the commit message.
"""

from __future__ import annotations

import hashlib

import pytest

from skyflock.api import simulate
from skyflock.config import load_scenario

SINR = ['comms.link="sinr"', "comms.delay=0.2", "comms.max_age=0.6"]
FAULTS = ["faults.agents=[0, 3, 7]", "faults.additive=[0.4, -0.3]", "faults.multiplicative=0.6",
          "faults.start=4", "noise.outer=0.5"]  # fmt: skip

# name: (preset, overrides, threads)
SCENARIOS = {
    "default": ("default", [], 1),
    "paper": ("paper", ["run.duration=300", "mission.target=[1500.0, 1000.0]"], 1),  # old target
    "olfati2006": ("olfati2006", ["run.duration=20"], 1),
    "vicsek1995": ("vicsek1995", ["run.duration=300"], 1),
    "viragh2014": ("viragh2014", ["run.duration=120"], 1),
    "implicit_leaders": ("implicit_leaders", ["run.duration=20"], 1),
    "tracking": ("tracking", ["run.duration=60"], 1),
    "storm": ("tiny", ['weather.preset="storm"'], 1),
    "shear_wind_3d": ("tiny", ["run.dims=3", "weather.wind_speed=6", "weather.shear_exponent=0.2",
                               'weather.turbulence="dryden"', "weather.altitude=30"], 1),
    "faults_rls": ("tiny", [*FAULTS, 'faults.estimator="rls"', "faults.compensate=true"], 1),
    "faults_batch": ("tiny", [*FAULTS, 'faults.estimator="batch"', "faults.window=3",
                              "faults.compensate=true"], 1),
    "faults_only": ("tiny", FAULTS, 1),
    "lossy": ("tiny", ['comms.link="lossy"', "comms.loss_range=40", "comms.max_age=0.6"], 1),
    "sinr_tdma": ("tiny", [*SINR, 'comms.mac="tdma"', "comms.slots=5"], 1),
    "sinr_csma": ("tiny", [*SINR, 'comms.mac="csma"', "comms.slots=4", 'comms.fading="rayleigh"'],
                  1),
    "sinr_aloha": ("tiny", [*SINR, 'comms.mac="aloha"', "comms.tx_probability=0.7",
                            'comms.fading="rician"'], 1),
    "periodic": ("tiny", ['arena.shape="periodic"', "arena.size=120", "comms.range=40"], 1),
    "three_d": ("tiny", ["run.dims=3", 'arena.shape="none"'], 1),
    "crash_battery": ("tiny", ['vehicle.collisions="crash"', 'vehicle.power_model="rotary_wing"',
                               "vehicle.battery_energy=4000", "vehicle.battery_reserve=1000",
                               "swarm.min_separation=3", "swarm.extent=30",
                               "controller.p_rep=0.02"], 1),
    "threaded_lossy": ("default", ["swarm.count=2500", "arena.size=2300", "swarm.extent=1000",
                                   "run.duration=2", 'comms.link="lossy"'], 2),
}  # fmt: skip

DIGESTS = {
    "default": "d776636f9cabaf96fae970eee1ab0309efe7bda82775330f03d7679a7a081c68",
    "paper": "26b8cd442c6e1d51f0efe8428e8d6158ff413ebb7f0e536bf22ff1c304e27fc6",
    "olfati2006": "9e074cec1ee1206463c79b072b03b80db12235568cb0a202161152af712b0342",
    "vicsek1995": "1de1f8fbdaa7e4eefe9142af1bee8b140b7dc2a4afc4932f7ca07a29dc832088",
    "viragh2014": "cd63b489b5c425a90be35694a479dd2e253739cb49070d699ed4b9fa53e83fc9",
    "implicit_leaders": "18ac89ff03eccf28aebc235512be353755febdcd278c1923cfca77a7b1db7a0b",
    "tracking": "e637497df3d6468e10f351f0b878feaad167e2242f8cd8efb4b35a03129931f8",
    "storm": "b92cc9c8a41c64c9ed52953d7640ad8c3c519f19a75707702cceb36c2560e625",
    "shear_wind_3d": "0811228b86f5696eb291287aeda3b0ffde174a54870af77d7efc78b778ae085f",
    "faults_rls": "cccaeccb86f5af4593c626e4fefb7666c26918875c4e16cba05537e1e39e4d5c",
    "faults_batch": "ebeddc41678dc88d6b7ca137be3c9d094bca3744258431e042b3f393f3856080",
    "faults_only": "7e5ace4574412ad22b5c5fef17c4a96f77484b3eb04467cec2f213e2852dc23d",
    "lossy": "945bebd224923e541ffcd1f942ffadac59861008764bf7082433d1bac8844639",
    "sinr_tdma": "d8580811d2fc508f09e2614211a5e1e2b5cc8f7f5d47134093fc31c63df938a2",
    "sinr_csma": "d9a2ab9f912b7990b69f9002809f7da14d09dc331499a6cd2048370a023e61f4",
    "sinr_aloha": "bbfc17a262308a4c69dcd1eac323570043cfbafddaa26c88d358c187a69b13bd",
    "periodic": "d9744b6391f8d28ed399f1aa0aa6bba6e5a7c3a98ea8362cb601a2877e14ba55",
    "three_d": "08a2aac18e56e923b402b8eea32db7da65988cbae7cf556297f06d1e853d3524",
    "crash_battery": "bfc33afe1fd13c43f797ce76031d2e7c7f76f9359db9a8f0eb6d0e284b19d750",
    "threaded_lossy": "7a99d866c83fec2c4d8ee598311d1a67cca20b8e60b909be93258596c84f4195",
}


def digest(name: str) -> str:
    """SHA-256 (hex) of every data variable of one scenario's recording, by name."""
    preset, overrides, threads = SCENARIOS[name]
    traj = simulate(load_scenario(preset, overrides), metrics=False, threads=threads)
    h = hashlib.sha256()
    for field in sorted(traj.data_vars):
        h.update(field.encode())
        h.update(traj[field].values.tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_fixed_seed_gives_the_stored_trajectory(name):
    assert digest(name) == DIGESTS[name]


if __name__ == "__main__":  # print the digests to paste above (after an intended change)
    for key in SCENARIOS:
        print(f'    "{key}": "{digest(key)}",')
