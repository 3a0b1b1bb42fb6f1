"""A hybrid run of a stored quadruped stride, start to report.

:func:`simulate_gait` runs :class:`~spacegaits_ocp.simulate.quadruped.hybrid.QuadrupedHybridSimulator`
on a ground profile (designing the stride feedback first, :func:`design_stride_feedback`)
and assembles the :class:`~spacegaits_ocp.simulate.quadruped.records.HybridSimulationResult`:
strides survived and why the run stopped, per stride the drift of the body state at
the reference leg's touchdown from the optimal one, energy and work per stride (with
the energy balance residual), the return-map multipliers at apex (central finite
differences of the one-stride map of the apex state and the controller clocks), and
the Hildebrand duty factors and phase relationship of the simulated motion beside the
optimiser's.  :func:`simulate_reference` does so on a terrain of
:mod:`spacegaits_ocp.terrain.files` (:func:`terrain_profile`: the terrain in the model's
slope axes).
"""

from __future__ import annotations

import math
import time

import numpy as np

from spacegaits_ocp.analysis.hildebrand import classify
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.quadruped_controllers import StrideFeedback
from spacegaits_ocp.models.quadruped_reference import HILDEBRAND_FEET, GaitReference
from spacegaits_ocp.models.virtual_leg import PARAM_ROLES
from spacegaits_ocp.simulate.quadruped.hybrid import QuadrupedHybridSimulator
from spacegaits_ocp.simulate.quadruped.records import HybridSimulationResult
from spacegaits_ocp.simulate.quadruped.settings import SimulationSettings
from spacegaits_ocp.terrain.path import GroundProfile, TerrainArea, TerrainPath


def _hildebrand(t, contacts, y, notes, label):
    try:
        res = classify(t, contacts, y)
    except InputError as err:
        notes.append(f"{label}: Hildebrand analysis not possible ({err.message()})")
        return None
    return res


def design_stride_feedback(reference: GaitReference, settings: SimulationSettings | None = None,
                           params: np.ndarray | None = None) -> StrideFeedback | None:
    """The apex LQR stride feedback about the optimal orbit, on the optimiser's ground.

    The orbit is periodic only on the flat rigid ground it was optimised for, so
    the linearisation is made there (with ``params``, e.g. another gravity) and the
    gain is then used on any terrain.
    """
    settings = settings or SimulationSettings()
    sim = QuadrupedHybridSimulator(reference, settings, None, params)
    first = sim.run(record=False, stop_at_apex=1)
    if first.stop[0] != "apex":
        return None
    return sim.design_feedback(first.apex[0][0])


def simulate_gait(reference: GaitReference, settings: SimulationSettings | None = None,
                  profile: GroundProfile | None = None, params: np.ndarray | None = None,
                  terrain_name: str = "flat rigid (the optimiser's ground)",
                  feedback: StrideFeedback | None = None) -> HybridSimulationResult:
    """Run the hybrid simulation of a stored stride and report.

    Parameters
    ----------
    reference : GaitReference
    settings : SimulationSettings, optional
    profile : GroundProfile, optional
        Terrain in slope axes (default flat rigid).
    params : numpy.ndarray, optional
        Parameter vector (default the reference's).
    terrain_name : str
    feedback : StrideFeedback, optional
        A stride feedback designed before (:func:`design_stride_feedback`); default:
        designed here when ``settings.stride_feedback``.

    Returns
    -------
    HybridSimulationResult
    """
    settings = settings or SimulationSettings()
    sim = QuadrupedHybridSimulator(reference, settings, profile, params, terrain_name)
    notes = []
    design_time = 0.0
    if settings.stride_feedback and settings.controller == "optimal" and feedback is None:
        t1 = time.perf_counter()
        feedback = design_stride_feedback(reference, settings, params)
        design_time = time.perf_counter() - t1
        if feedback is None:
            notes.append("stride feedback: not designed (the first stride did not reach an apex, or the "
                         "linearisation or the Riccati equation failed); feed-forward and flight PD only")
    if not settings.stride_feedback or settings.controller != "optimal":
        feedback = None
    sim.feedback = feedback
    t0 = time.perf_counter()
    out = sim.run()
    wall = time.perf_counter() - t0
    reason, detail, slip, t_stop = out.stop
    prof = sim.profile
    footprints = [{"segment": int(seg), "x": float(0.5 * (prof.xs[seg] + prof.xs[seg + 1])),
                   "impacts": int(sp.impact - 1), "surface_depth": float(sp.surface),
                   "lambda_c": float(sp.lambda_c), "lambda_r": float(sp.lambda_r)}
                  for seg, sp in sorted(sim.spots.items())]
    lay = sim.layout
    # Hildebrand: optimiser (the stored stride repeated) and simulation
    t_o, c_o = reference.contact_record()
    opt = _hildebrand(t_o, c_o, None, notes, "optimal stride")
    optimal = {"duty_factor": reference.duty_factors(),
               "phase_relationship": None if opt is None else opt.phase_relationship,
               "gait": None if opt is None else opt.gait}
    simulated = {"duty_factor": None, "phase_relationship": None, "gait": None, "steady_from": None}
    table = out.table() if out.record else {}
    if out.record and out.completed >= 2:
        feet = [HILDEBRAND_FEET[leg] for leg in sim.legs]
        contacts = {f: table[f"contact_{f}"] for f in feet}
        res = _hildebrand(table["t"], contacts, table[f"com_{lay.vertical}"], notes, "simulation")
        if res is not None:
            simulated = {"duty_factor": res.duty_factor, "phase_relationship": res.phase_relationship,
                         "gait": res.gait, "steady_from": res.steady_from,
                         "mean_duty_factor": res.mean_duty_factor, "notes": list(res.notes)}
    elif out.record:
        notes.append("fewer than 2 strides: no Hildebrand analysis of the simulation")
    max_ratio = {}
    if table:
        for leg in sim.legs:
            foot = HILDEBRAND_FEET[leg]
            st_mask = np.asarray(table[f"contact_{foot}"]) == 1
            ft = np.asarray(table[f"grf_{leg}_{lay.horizontal}"])[st_mask]
            fn = np.asarray(table[f"grf_{leg}_{lay.vertical}"])[st_mask]
            loaded = fn > settings.slip_tolerance * sim.weight
            max_ratio[foot] = float(np.max(np.abs(ft[loaded]) / fn[loaded])) if np.any(loaded) else None
    df_err = {}
    if simulated["duty_factor"]:
        for f, v in simulated["duty_factor"].items():
            o = optimal["duty_factor"].get(f)
            df_err[f] = None if (v is None or o is None) else abs(v - o)
    strides = out.strides
    drift_max = max((s.drift["max_abs"] for s in strides), default=float("nan"))
    eps = {}
    if strides:
        for key in ("actuator_work", "actuator_abs_work", "damper_work", "soil_work", "impact_loss",
                    "energy_balance_error"):
            eps[key] = float(np.mean([getattr(s, key) for s in strides]))
        eps["energy_balance_error_max"] = float(max(abs(s.energy_balance_error) for s in strides))
        eps["mean_speed"] = float(np.mean([s.speed for s in strides]))
    rm, rm_time = None, 0.0
    if settings.return_map and out.apex:
        t1 = time.perf_counter()
        rm = sim.return_map(out.apex[0][0])
        rm_time = time.perf_counter() - t1
        if rm is None:
            notes.append("return map: a perturbed stride did not reach the next apex")
    elif settings.return_map:
        notes.append("return map: no apex of the apex flight was reached")
    if rm is not None and profile is not None:
        notes.append(f"return map linearised at the first apex on this terrain, which need not lie on a periodic "
                     f"orbit here (fixed-point residual {rm.fixed_point_residual:.3g})")
    if not sim.profile.rigid:
        notes.append("compliant soil: the stance foot is a small mass on the soil law; the energy balance "
                     "residual includes the foot's velocity missing from the leg's inertial terms")
    return HybridSimulationResult(
        strides_requested=settings.strides, strides_completed=out.completed, stopped_because=reason,
        stop_detail=detail, stop_time=float(t_stop), slip=slip, strides=strides, drift_max=drift_max,
        energy_per_stride=eps, return_map=rm, optimal=optimal, simulated=simulated, duty_factor_error=df_err,
        samples=table, events=out.events, wall_time=wall, return_map_time=rm_time, settings=settings,
        terrain=terrain_name, notes=notes, stride_feedback=feedback, feedback_design_time=design_time,
        max_friction_ratio=max_ratio, footprints=footprints)


def terrain_profile(reference: GaitReference, terrain) -> GroundProfile:
    """The terrain in the model's slope axes, anchored under the first stance foot.

    A path runs along the model's horizontal coordinate; an area gives its
    centre line along x (sagittal) or its first row across (coronal: the
    lateral ground under the left and right feet).
    """
    p = reference.params
    phi = float(p[PARAM_ROLES.index("incline")])
    ph0 = reference.model.phase(reference.start_phase)
    if ph0.stance_legs:
        leg = ph0.stance_legs[0]
        j = reference.model.layout.legs.index(leg)
        anchor = float(p[PARAM_ROLES.index("foot_" + "ab"[j] + "_h")])
    else:
        anchor = float(reference.start_state[0])
    if isinstance(terrain, TerrainArea):
        if reference.model.layout.model == "coronal":
            angles = np.asarray(terrain.roll[0])
            gidx = np.asarray(terrain.ground_index[0])
            seg = terrain.cell_width
            start = -0.5 * angles.size * seg
        else:
            mid = terrain.pitch.shape[1] // 2
            angles = np.asarray(terrain.pitch[:, mid])
            gidx = np.asarray(terrain.ground_index[:, mid])
            seg, start = terrain.cell_length, terrain.start
        terrain = TerrainPath(name=terrain.name, segment_length=seg, angles=angles, global_angles=angles,
                              ground_index=gidx, grounds=terrain.grounds, start=start, body=terrain.body,
                              gravity=terrain.gravity)
    return terrain.profile(phi, anchor)


def simulate_reference(reference: GaitReference, terrain=None, settings: SimulationSettings | None = None,
                       progress=None, feedback=None) -> HybridSimulationResult:
    """Simulate a reference stride on a terrain (None: the optimiser's flat rigid ground).

    The terrain's gravity (from its body or ``gravity`` key) replaces the gait's
    when it is given and differs (noted in the result).  ``feedback``: a stride
    feedback designed before (else designed on the optimiser's ground).
    """
    params = reference.params.copy()
    notes = []
    profile = None
    name = "flat rigid (the optimiser's ground)"
    if terrain is not None:
        profile = terrain_profile(reference, terrain)
        name = terrain.name
        g_gait = float(params[PARAM_ROLES.index("gravity")])
        k_leg = reference.design.get("k_leg")
        k_used = float(params[PARAM_ROLES.index("stiffness")])
        if not profile.rigid and k_leg is not None and not math.isclose(k_leg, k_used, rel_tol=1e-9):
            # the optimiser lumped leg and soil into a series spring; here the soil is modelled
            params[PARAM_ROLES.index("stiffness")] = k_leg
            notes.append(f"compliant terrain: the leg's own stiffness k_leg = {k_leg:.6g} N/m used instead of the "
                         f"optimiser's leg-soil series equivalent {k_used:.6g} N/m")
        if terrain.gravity is not None and not math.isclose(terrain.gravity, g_gait, rel_tol=1e-9):
            params[PARAM_ROLES.index("gravity")] = terrain.gravity
            notes.append(f"gravity of the terrain ({terrain.gravity:.5g} m/s^2) used instead of the gait's "
                         f"({g_gait:.5g} m/s^2)")
    if progress:
        progress(f"simulating {settings.strides if settings else 65} strides on {name}")
    res = simulate_gait(reference, settings, profile, params, terrain_name=name, feedback=feedback)
    res.notes = notes + res.notes
    return res


__all__ = ["design_stride_feedback", "simulate_gait", "simulate_reference", "terrain_profile"]
