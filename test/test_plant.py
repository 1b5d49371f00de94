"""
The fixed-step hydraulic plant and the Solver's hydraulic mode (no DDS).

References: the variable-step BDF integration of the same model
(``coupling.simulate``, the path whose energy balance closes to 1e-6), the
pump's flow over the piston area, the metering-edge law at the open-centre
pressures, the closed-form kinematics of the published poses, and the
mechanism's cylinder-command echo when the mode changes.
"""

import math

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from wheel_loader_kinematics.bag.common import BagError
from wheel_loader_kinematics.compound import initial_state, inverse, verify_state
from wheel_loader_kinematics.hydraulics.circuit import load_circuit
from wheel_loader_kinematics.hydraulics.coupling import simulate
from wheel_loader_kinematics.hydraulics.plant import GAMMA, open_centre_pressures, Plant
from wheel_loader_kinematics.hydraulics.valves import orifice
from wheel_loader_kinematics.mechanism import li2015
from wheel_loader_kinematics.messages import Solver, SolverParams

MS = 1_000_000


@pytest.fixture(scope='module')
def loader():
    return load_circuit('loader_5t')


def _q0(linkage):
    layout = initial_state(linkage.mechanism)
    return float(layout.theta2), float(layout.theta14)


def _valves(lift, bucket):
    return JointState(name=['lift_valve', 'bucket_valve'], position=[lift, bucket])


def test_sdirk_coefficient_is_the_l_stable_root():
    # gamma^2 - 2 gamma + 1/2 = 0 makes the two-stage SDIRK of order 2 and, stiffly
    # accurate, L-stable: its stability function R(z) = (1 + (1 - 2 gamma) z) /
    # (1 - gamma z)^2 goes to 0 as z -> -inf.
    assert GAMMA * GAMMA - 2.0 * GAMMA + 0.5 == pytest.approx(0.0, abs=1e-15)

    def r(z):
        return (1.0 + (1.0 - 2.0 * GAMMA) * z) / (1.0 - GAMMA * z) ** 2

    assert abs(r(-1e8)) < 1e-7
    assert all(abs(r(z)) < 1.0 for z in (-0.1, -1.0, -10.0, -1e3))


def test_open_centre_pressures_pass_the_pump_flow(loader):
    _, c = loader
    supply, carry = open_centre_pressures(c)
    flow = c.pump.flow
    law = (c.discharge_coefficient, c.oil_density, c.laminar_pressure)
    assert orifice(c.lift_spool.centre, carry - c.tank_pressure, *law) == pytest.approx(
        flow, rel=1e-9)
    assert orifice(c.bucket_spool.centre, supply - carry, *law) == pytest.approx(
        flow, rel=1e-9)


def test_plant_at_rest_with_centred_spools_stays_at_rest(loader):
    linkage, circuit = loader
    plant = Plant(linkage, circuit.with_leakage(0.0), _q0(linkage), payload=3000.0)
    start = plant.y.copy()
    plant.advance(2.0, (0.0, 0.0))
    out = plant.output()
    assert np.max(np.abs(plant.y[:2] - start[:2])) < 1e-9
    assert abs(out.state.omega2) < 1e-8 and abs(out.state.omega14) < 1e-8
    # Idling: the pump's flow goes through the open centres, none over the relief.
    assert out.flows['relief'] == 0.0
    assert out.flows['lift_centre'] == pytest.approx(circuit.pump.flow, rel=1e-6)


def test_plant_raises_at_the_flow_limited_speed_and_follows_the_bdf_reference(loader):
    linkage, circuit = loader
    circuit = circuit.with_leakage(0.0)
    q0 = _q0(linkage)
    plant = Plant(linkage, circuit, q0, max_step=0.01)
    times, r3 = [], []
    for _ in range(32):
        plant.advance(0.05, (0.0, 1.0))
        out = plant.output()
        verify_state(linkage.mechanism, out.state)
        times.append(plant.time)
        r3.append(float(out.state.r3))
    times, r3 = np.array(times), np.array(r3)
    lift = linkage.cylinders()[0]
    late = times > 0.6
    speed = np.polyfit(times[late], r3[late], 1)[0]
    assert speed == pytest.approx(circuit.pump.flow / lift.piston_area, rel=0.01)
    # The same model by the variable-step reference: the paths agree to the fixed
    # step's truncation error (a millimetre of cylinder travel).
    idle = (*open_centre_pressures(circuit),)
    run = simulate(linkage, circuit, lambda _: (0.0, 1.0), q0, (0.0, float(times[-1])),
                   t_eval=times, pressures0=(*idle, *Plant(linkage, circuit, q0).y[10:14]))
    assert np.max(np.abs(run.state.r3 - r3)) < 1.5e-3
    assert np.max(np.abs(run.state.r3 - r3)) > 0.0
    # Both schemes' states are those of the closed-form kinematics at their q.
    state = inverse(linkage.mechanism, float(plant.y[0]), float(plant.y[1]))
    assert state.r3 == pytest.approx(r3[-1], abs=1e-12)


def test_plant_forces_are_the_chamber_force_balance(loader):
    linkage, circuit = loader
    plant = Plant(linkage, circuit, _q0(linkage), payload=1000.0)
    plant.advance(0.4, (0.5, 0.8))
    out = plant.output()
    lift, bucket = linkage.cylinders()
    p = out.pressures
    for k, cyl, a, b in ((0, lift, 'p_lift_piston', 'p_lift_annulus'),
                         (1, bucket, 'p_bucket_piston', 'p_bucket_annulus')):
        balance = p[a] * cyl.piston_area - p[b] * cyl.annulus_area - out.friction[k] \
            + out.stop_forces[k]
        assert out.forces[k] == pytest.approx(balance, rel=1e-12)
    chambers = (circuit.lift_cylinder, circuit.bucket_cylinder)
    rates = (out.state.r3_dot, out.state.r8_dot)
    for k in (0, 1):
        assert out.friction[k] == pytest.approx(chambers[k].friction(float(rates[k])),
                                                rel=1e-9, abs=1e-9)


def test_solver_refuses_valve_commands_without_a_circuit():
    solver = Solver(li2015())
    solver.on_valve_command(_valves(0.5, 0.0), 0)
    assert solver.last_rejection.kind == 'no_hydraulics'
    assert solver.mode == 'initial'
    with pytest.raises(ValueError, match='engine_speed_rpm'):
        SolverParams(engine_speed_rpm=-1.0).validate()
    with pytest.raises(ValueError, match='engine_speed_rpm'):
        SolverParams(engine_speed_rpm=math.nan).validate()


def test_mode_changes_valve_cylinder_valve_are_continuous(loader):
    linkage, circuit = loader
    m = linkage.mechanism
    solver = Solver(m, SolverParams(input_timeout=0.5), circuit)
    now = 1000 * MS
    solver.tick(now)
    solver.on_valve_command(_valves(1.0, 0.0), now)
    for _ in range(40):
        now += 10 * MS
        solver.tick(now)
    moving = solver.state
    assert solver.mode == 'hydraulic' and moving.r3_dot > 0.05
    # A cylinder command: forward mode, its lengths echoed exactly.
    command = JointState(name=['lift_cylinder', 'bucket_cylinder'],
                         position=[float(moving.r3), float(moving.r8)])
    now += 10 * MS
    solver.on_cylinder_command(command, now)
    out = solver.tick(now)
    assert solver.mode == 'cylinder'
    assert list(out.loop_state.position[2:4]) == [float(moving.r3), float(moving.r8)]
    # Back to valves: the plant starts from the pose being published, at its rates.
    held = solver.state
    now += 10 * MS
    solver.on_valve_command(_valves(0.0, 0.0), now)
    solver.tick(now)
    assert solver.mode == 'hydraulic'
    assert float(solver.state.r3) == pytest.approx(float(held.r3), abs=1e-12)
    previous = solver.state
    for _ in range(20):
        now += 10 * MS
        solver.tick(now)
        state = solver.state
        verify_state(m, state)
        # Centred spools: the arm stays where it was, a few micrometres of oil spring.
        assert abs(float(state.r3) - float(previous.r3)) < 1e-3
        previous = state
    assert abs(float(solver.state.r3) - float(held.r3)) < 1e-3
    assert solver.refused_ticks == 0


def test_engine_speed_setting_reaches_the_running_plant(loader):
    linkage, circuit = loader
    solver = Solver(linkage.mechanism, SolverParams(), circuit)
    solver.on_valve_command(_valves(0.2, 0.0), 0)
    solver.tick(10 * MS)
    values = solver.status(10 * MS)[2]
    assert float(values['hydraulic.pump_flow']) == pytest.approx(circuit.pump.flow, rel=1e-8)
    solver.set_params(SolverParams(engine_speed_rpm=1500.0), 10 * MS)
    solver.tick(20 * MS)
    values = solver.status(20 * MS)[2]
    expected = circuit.with_engine_speed(1500.0).pump.flow
    assert float(values['hydraulic.pump_flow']) == pytest.approx(expected, rel=1e-8)
    assert values['hydraulic.engine_speed_rpm'] == '1500'


def test_replay_refuses_a_recording_of_the_hydraulic_mode(tmp_path):
    from mcap.writer import Writer
    from wheel_loader_kinematics.bag.replay import replay

    path = tmp_path / 'valves.mcap'
    with path.open('wb') as stream:
        writer = Writer(stream)
        writer.start()
        schema = writer.register_schema('sensor_msgs/msg/JointState', 'ros2msg', b'')
        for topic in ('/valve_command', '/joint_states'):
            channel = writer.register_channel(topic, 'cdr', schema)
            writer.add_message(channel, 1, b'', 1)
        writer.finish()
    with pytest.raises(BagError, match='valve_command was recorded: the hydraulic mode'):
        replay(path)
    # bag_recorder subscribes valve_command by default: an empty channel replays as before
    # (this bag then fails for what it lacks, not for the valve channel).
    empty = tmp_path / 'empty_valves.mcap'
    with empty.open('wb') as stream:
        writer = Writer(stream)
        writer.start()
        schema = writer.register_schema('sensor_msgs/msg/JointState', 'ros2msg', b'')
        writer.register_channel('/valve_command', 'cdr', schema)
        writer.finish()
    with pytest.raises(BagError) as refused:
        replay(empty)
    assert 'valve_command' not in str(refused.value)


def test_plant_pressures_never_fall_below_the_vapour_pressure(loader):
    linkage, circuit = loader
    m = linkage.mechanism
    from wheel_loader_kinematics.compound import forward
    start = forward(m, 1.95, 1.6)
    plant = Plant(linkage, circuit, (float(start.theta2), float(start.theta14)))
    lowest = np.inf
    for command in ((-1.0, -1.0), (1.0, 1.0), (0.0, -1.0)):
        for _ in range(30):
            plant.advance(0.02, command)
            lowest = min(lowest, float(np.min(plant.y[8:14])))
    assert lowest >= circuit.vapour_pressure
    assert lowest < circuit.tank_pressure  # the lowering does draw a chamber below tank


def _held_after_a_lift(linkage, circuit, params):
    """Return a Solver that raised the arm for 0.3 s and went stale (spools centred, held)."""
    solver = Solver(linkage.mechanism, params, circuit)
    now = 0
    for _ in range(30):
        solver.on_valve_command(_valves(0.5, 0.0), now)
        solver.tick(now)
        now += 10 * MS
    now += round(params.input_timeout * 1e9) + 20 * MS
    solver.tick(now)
    assert solver.mode == 'hydraulic' and 'spools centred' in solver.status(now)[1]
    return solver, now


def test_a_payload_change_while_held_takes_the_new_holding_pressures(loader):
    # The chambers of a held machine carry the load it holds: after a change of
    # payload_mass, the held tick's cylinder forces are the statics of the new load,
    # and centred spools keep the arm where it is (no sag from the old pressures).
    from wheel_loader_kinematics.loader.dynamics import cylinder_efforts

    linkage, circuit = loader
    solver, now = _held_after_a_lift(linkage, circuit, SolverParams())
    held = solver.state
    solver.set_params(SolverParams(payload_mass=3000.0), now)
    now += 10 * MS
    solver.tick(now)
    statics = cylinder_efforts(linkage, solver.state, 3000.0)
    for name in ('lift_cylinder_force', 'bucket_cylinder_force'):
        assert solver.efforts[name] == pytest.approx(statics[name], rel=1e-6)
    # Centred commands for 0.5 s: the arm holds the new load, creeping only by the
    # modelled leakage (about 13 um/s here); the old holding pressures under the new
    # load let it sag 0.4 mm on the oil spring, at up to 18 mm/s.
    for _ in range(50):
        solver.on_valve_command(_valves(0.0, 0.0), now)
        now += 10 * MS
        solver.tick(now)
        assert abs(float(solver.state.r3_dot)) < 1e-4
        assert abs(float(solver.state.r8_dot)) < 1e-4
    assert abs(float(solver.state.r3) - float(held.r3)) < 2e-5
    assert abs(float(solver.state.r8) - float(held.r8)) < 2e-5
    assert solver.refused_ticks == 0
