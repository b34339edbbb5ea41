"""Time one coupled piping step on the GPU, with and without CUDA-graph capture (probe)."""
import sys, time, traceback
import warp as wp
import warpsph
from warpsph.simulation import Simulation
wp.config.log_level = wp.LOG_WARNING
dx = float(sys.argv[1]) if len(sys.argv) > 1 else 0.00125
for graph in (False, True):
    sc = warpsph.builtin_scene("sheet-pile-loose"); sc.solver.dx = dx
    try:
        sim = Simulation(sc, "cuda:0", graph=graph)
        n = sum(len(v["position"]) for v in sim.frame().layers.values())
        sim.advance_to(0.002); wp.synchronize()
        s0 = sim.state.step; t0 = time.perf_counter()
        sim.advance_to(0.012); wp.synchronize()
        dt = time.perf_counter() - t0; ns = sim.state.step - s0
        print(f"graph={graph} dx={dx} particles={n} steps={ns} ms/step={1e3*dt/ns:.3f} particle-steps/s={n*ns/dt:.3g}", flush=True)
    except Exception:
        print(f"graph={graph}: failed"); traceback.print_exc()
