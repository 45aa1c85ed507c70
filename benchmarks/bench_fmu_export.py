"""Cost of one doStep of the exported damping-controller FMU: fmpy vs raw ctypes vs C.

Builds the FMI 2.0 and FMI 3.0 controller FMUs from source into a temporary folder and, for
each, times in one run and side by side:

- fmpy:   the FMU2Slave / FMU3Slave methods (doStep alone, and a full sample: set the 7
          inputs, doStep, get the 6 outputs);
- ctypes: the same calls on the shared library through ctypes, with argument types declared
          once and the value-reference arrays prepared once (what a lean Python importer does);
- C:      a tiny C program that dlopens the library and loops over the same calls (the
          floor: the controller's own cost plus a function call).

Each figure is the median over --repeats batches of the per-call time of a batch of --calls
calls. The closed-loop real-time factor with the native controller vs the exported FMU needs
the project's FMU import block (fmu/block.py), which does not exist yet: not measured here.

    python benchmarks/bench_fmu_export.py [--calls 20000] [--repeats 7]
"""

from __future__ import annotations

import argparse
import ctypes
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fmu.export import MODEL_IDENTIFIER, export_controller_fmu  # noqa: E402
from fmu.packaging import fmi_header_dir  # noqa: E402

H = 1.0 / 400.0
INPUT_VRS = [1, 2, 3, 4, 5, 6, 7]
OUTPUT_VRS = [11, 12, 13, 14, 15, 16]
INPUT_VALUES = [0.05, -0.08, 0.02, 0.99, 0.01, -0.01, 0.1]


def _median_per_call(function, calls: int, repeats: int) -> float:
    """Median over repeats of (time of `calls` calls) / calls [s]; one warm-up batch."""
    function(calls // 10 + 1)
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function(calls)
        samples.append((time.perf_counter() - start) / calls)
    return statistics.median(samples)


# ------------------------------------------------------------------------------ fmpy

def bench_fmpy(path: Path, version: int, calls: int, repeats: int) -> dict[str, float]:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    unzipdir = extract(str(path))
    cls = FMU2Slave if version == 2 else FMU3Slave
    fmu = cls(guid=md.guid, unzipDirectory=unzipdir,
              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    fmu.instantiate()
    if version == 2:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        set_inputs, get_outputs = fmu.setReal, fmu.getReal
    else:
        fmu.enterInitializationMode(startTime=0.0)
        set_inputs, get_outputs = fmu.setFloat64, fmu.getFloat64
    fmu.exitInitializationMode()
    clock = {"t": 0.0}

    def steps(n):
        t = clock["t"]
        for _ in range(n):
            fmu.doStep(t, H)
            t += H
        clock["t"] = t

    def samples(n):
        t = clock["t"]
        for _ in range(n):
            set_inputs(INPUT_VRS, INPUT_VALUES)
            fmu.doStep(t, H)
            get_outputs(OUTPUT_VRS)
            t += H
        clock["t"] = t

    result = {"doStep": _median_per_call(steps, calls, repeats),
              "sample": _median_per_call(samples, calls, repeats)}
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)
    return result


# ------------------------------------------------------------------------------ ctypes

_LOGGER2 = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int,
                            ctypes.c_char_p, ctypes.c_char_p)
_ALLOCATE = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
_FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)
_STEP_FINISHED = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int)
_LOG3 = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)


class _Callbacks2(ctypes.Structure):
    _fields_ = [("logger", _LOGGER2), ("allocateMemory", _ALLOCATE), ("freeMemory", _FREE),
                ("stepFinished", _STEP_FINISHED), ("componentEnvironment", ctypes.c_void_p)]


def _check(status: int, what: str) -> None:
    if status != 0:
        raise RuntimeError(f"{what} returned status {status}")


def bench_ctypes(library: Path, token: str, version: int, calls: int,
                 repeats: int) -> dict[str, float]:
    lib = ctypes.CDLL(str(library))
    c_double_p = ctypes.POINTER(ctypes.c_double)
    c_uint_p = ctypes.POINTER(ctypes.c_uint)
    libc = ctypes.CDLL(None)
    keep = []  # callbacks must outlive the instance
    if version == 2:
        callbacks = _Callbacks2(_LOGGER2(lambda *args: None),
                                _ALLOCATE(lambda n, size: libc.calloc(n, size)),
                                _FREE(lambda p: libc.free(ctypes.c_void_p(p))),
                                _STEP_FINISHED(0), None)
        libc.calloc.restype = ctypes.c_void_p
        libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
        keep.append(callbacks)
        lib.fmi2Instantiate.restype = ctypes.c_void_p
        lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                                        ctypes.c_char_p, ctypes.POINTER(_Callbacks2),
                                        ctypes.c_int, ctypes.c_int]
        instance = lib.fmi2Instantiate(b"bench", 1, token.encode(), b"", ctypes.byref(callbacks),
                                       0, 0)
        for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                     "fmi2Terminate"):
            getattr(lib, name).argtypes = [ctypes.c_void_p]
        lib.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double,
                                            ctypes.c_double, ctypes.c_int, ctypes.c_double]
        _check(lib.fmi2SetupExperiment(instance, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment")
        _check(lib.fmi2EnterInitializationMode(instance), "fmi2EnterInitializationMode")
        _check(lib.fmi2ExitInitializationMode(instance), "fmi2ExitInitializationMode")
        do_step = lib.fmi2DoStep
        do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        set_real, get_real = lib.fmi2SetReal, lib.fmi2GetReal
        for function in (set_real, get_real):
            function.argtypes = [ctypes.c_void_p, c_uint_p, ctypes.c_size_t, c_double_p]
        in_vr = (ctypes.c_uint * 7)(*INPUT_VRS)
        out_vr = (ctypes.c_uint * 6)(*OUTPUT_VRS)
        in_values = (ctypes.c_double * 7)(*INPUT_VALUES)
        out_values = (ctypes.c_double * 6)()

        def step(t):
            return do_step(instance, t, H, 1)

        def sample(t):
            set_real(instance, in_vr, 7, in_values)
            status = do_step(instance, t, H, 1)
            get_real(instance, out_vr, 6, out_values)
            return status

        def finish():
            lib.fmi2Terminate(instance)
            lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
            lib.fmi2FreeInstance(instance)
    else:
        log = _LOG3(lambda *args: None)
        keep.append(log)
        lib.fmi3InstantiateCoSimulation.restype = ctypes.c_void_p
        lib.fmi3InstantiateCoSimulation.argtypes = [
            ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_bool, ctypes.c_bool,
            ctypes.c_bool, ctypes.c_bool, c_uint_p, ctypes.c_size_t, ctypes.c_void_p, _LOG3,
            ctypes.c_void_p]
        instance = lib.fmi3InstantiateCoSimulation(b"bench", token.encode(), b"", False, False,
                                                   False, False, None, 0, None, log, None)
        lib.fmi3EnterInitializationMode.argtypes = [ctypes.c_void_p, ctypes.c_bool,
                                                    ctypes.c_double, ctypes.c_double,
                                                    ctypes.c_bool, ctypes.c_double]
        _check(lib.fmi3EnterInitializationMode(instance, False, 0.0, 0.0, False, 0.0),
               "fmi3EnterInitializationMode")
        lib.fmi3ExitInitializationMode.argtypes = [ctypes.c_void_p]
        _check(lib.fmi3ExitInitializationMode(instance), "fmi3ExitInitializationMode")
        do_step = lib.fmi3DoStep
        c_bool_p = ctypes.POINTER(ctypes.c_bool)
        do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                            c_bool_p, c_bool_p, c_bool_p, c_double_p]
        flags = [ctypes.c_bool() for _ in range(3)]
        last = ctypes.c_double()
        refs = [ctypes.byref(flag) for flag in flags] + [ctypes.byref(last)]
        set_real, get_real = lib.fmi3SetFloat64, lib.fmi3GetFloat64
        for function in (set_real, get_real):
            function.argtypes = [ctypes.c_void_p, c_uint_p, ctypes.c_size_t, c_double_p,
                                 ctypes.c_size_t]
        in_vr = (ctypes.c_uint * 7)(*INPUT_VRS)
        out_vr = (ctypes.c_uint * 6)(*OUTPUT_VRS)
        in_values = (ctypes.c_double * 7)(*INPUT_VALUES)
        out_values = (ctypes.c_double * 6)()

        def step(t):
            return do_step(instance, t, H, True, *refs)

        def sample(t):
            set_real(instance, in_vr, 7, in_values, 7)
            status = do_step(instance, t, H, True, *refs)
            get_real(instance, out_vr, 6, out_values, 6)
            return status

        def finish():
            lib.fmi3Terminate.argtypes = [ctypes.c_void_p]
            lib.fmi3Terminate(instance)
            lib.fmi3FreeInstance.argtypes = [ctypes.c_void_p]
            lib.fmi3FreeInstance(instance)

    clock = {"t": 0.0}

    def loop(function):
        def run(n):
            t = clock["t"]
            for _ in range(n):
                function(t)
                t += H
            clock["t"] = t
        return run

    step(0.0)
    clock["t"] = H
    _check(sample(H), "doStep")
    clock["t"] = 2 * H
    result = {"doStep": _median_per_call(loop(step), calls, repeats),
              "sample": _median_per_call(loop(sample), calls, repeats)}
    finish()
    del keep
    return result


# ------------------------------------------------------------------------------ C

_C_HARNESS = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi%(v)dFunctions.h"

static double now(void) {
    struct timespec ts; clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
%(logger)s
int main(int argc, char **argv) {
    long calls = atol(argv[2]); int repeats = atoi(argv[3]);
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    const unsigned int in_vr[7] = {1, 2, 3, 4, 5, 6, 7};
    const unsigned int out_vr[6] = {11, 12, 13, 14, 15, 16};
    const double in_values[7] = {0.05, -0.08, 0.02, 0.99, 0.01, -0.01, 0.1};
    double out_values[6], t = 0.0, h = %(h)r;
    long i; int r, kind;
    if (!lib) { fprintf(stderr, "%%s\n", dlerror()); return 1; }
%(setup)s
    for (kind = 0; kind < 2; kind++) {
        for (r = 0; r <= repeats; r++) {
            double start = now();
            for (i = 0; i < calls; i++) {
                if (kind == 1) SET;
                if (STEP != 0) { fprintf(stderr, "doStep failed\n"); return 1; }
                if (kind == 1) GET;
                t += h;
            }
            if (r > 0) printf("%%d %%.9e\n", kind, (now() - start) / calls);
        }
    }
    return 0;
}
"""

_C_SETUP = {
    2: r"""
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)
        dlsym(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)
        dlsym(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)
        dlsym(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init = (fmi2ExitInitializationModeTYPE *)
        dlsym(lib, "fmi2ExitInitializationMode");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)
        dlsym(lib, "fmi2DoStep");
    fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)
        dlsym(lib, "fmi2SetReal");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)
        dlsym(lib, "fmi2GetReal");
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("bench", fmi2CoSimulation, "%(token)s", "", &callbacks, 0, 0);
    setup(c, 0, 0.0, 0.0, 0, 0.0); enter(c); exit_init(c);
#define SET set_real(c, in_vr, 7, in_values)
#define STEP do_step(c, t, h, 1)
#define GET get_real(c, out_vr, 6, out_values)
""",
    3: r"""
    fmi3InstantiateCoSimulationTYPE *instantiate = (fmi3InstantiateCoSimulationTYPE *)
        dlsym(lib, "fmi3InstantiateCoSimulation");
    fmi3EnterInitializationModeTYPE *enter = (fmi3EnterInitializationModeTYPE *)
        dlsym(lib, "fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *exit_init = (fmi3ExitInitializationModeTYPE *)
        dlsym(lib, "fmi3ExitInitializationMode");
    fmi3DoStepTYPE *do_step = (fmi3DoStepTYPE *)
        dlsym(lib, "fmi3DoStep");
    fmi3SetFloat64TYPE *set_real = (fmi3SetFloat64TYPE *)
        dlsym(lib, "fmi3SetFloat64");
    fmi3GetFloat64TYPE *get_real = (fmi3GetFloat64TYPE *)
        dlsym(lib, "fmi3GetFloat64");
    fmi3Boolean event, terminate, early; fmi3Float64 last;
    fmi3Instance c = instantiate("bench", "%(token)s", "", 0, 0, 0, 0, NULL, 0, NULL, logger, NULL);
    enter(c, 0, 0.0, 0.0, 0, 0.0); exit_init(c);
#define SET set_real(c, in_vr, 7, in_values, 7)
#define STEP do_step(c, t, h, 1, &event, &terminate, &early, &last)
#define GET get_real(c, out_vr, 6, out_values, 6)
""",
}

_C_LOGGER = {
    2: "static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, "
       "fmi2String c, fmi2String m, ...) { (void)e; (void)n; (void)s; (void)c; (void)m; }",
    3: "static void logger(fmi3InstanceEnvironment e, fmi3Status s, fmi3String c, "
       "fmi3String m) { (void)e; (void)s; (void)c; (void)m; }",
}


def bench_c(library: Path, token: str, version: int, calls: int, repeats: int,
            folder: Path) -> dict[str, float] | None:
    if shutil.which("gcc") is None:
        return None
    setup = _C_SETUP[version] % {"token": token}
    source = _C_HARNESS % {"v": version, "h": H, "setup": setup, "logger": _C_LOGGER[version]}
    path = folder / f"bench_fmi{version}.c"
    path.write_text(source)
    program = folder / f"bench_fmi{version}"
    subprocess.run(["gcc", "-O2", "-std=gnu99", "-I", str(fmi_header_dir()), "-o", str(program),
                    str(path), "-ldl"], check=True)
    output = subprocess.run([str(program), str(library), str(calls * 10), str(repeats)],
                            check=True, capture_output=True, text=True).stdout
    samples: dict[int, list[float]] = {0: [], 1: []}
    for line in output.split("\n"):
        if line.strip():
            kind, value = line.split()
            samples[int(kind)].append(float(value))
    return {"doStep": statistics.median(samples[0]), "sample": statistics.median(samples[1])}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--calls", type=int, default=20000, help="calls per timed batch")
    parser.add_argument("--repeats", type=int, default=7, help="timed batches (median)")
    parser.add_argument("--closed-loop-duration", type=float, default=60.0,
                        help="simulated time of the closed-loop comparison [s]")
    parser.add_argument("--closed-loop-repeats", type=int, default=3,
                        help="repeats of the closed-loop comparison (median)")
    args = parser.parse_args(argv)

    import zipfile

    from fmpy import read_model_description

    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-fmu-") as name:
        folder = Path(name)
        for version in (2, 3):
            path = export_controller_fmu(folder / f"c{version}.fmu", fmi_version=version,
                                         windows=False)
            platform = "linux64" if version == 2 else "x86_64-linux"
            unzipped = folder / f"c{version}"
            with zipfile.ZipFile(path) as archive:
                archive.extractall(unzipped)
            library = unzipped / "binaries" / platform / f"{MODEL_IDENTIFIER}.so"
            token = read_model_description(str(path)).guid
            via_fmpy = bench_fmpy(path, version, args.calls, args.repeats)
            via_ctypes = bench_ctypes(library, token, version, args.calls, args.repeats)
            via_c = bench_c(library, token, version, args.calls, args.repeats, folder)
            for what in ("doStep", "sample"):
                rows.append((version, what, via_fmpy[what], via_ctypes[what],
                             via_c[what] if via_c else float("nan")))

    print(f"exported controller FMU, h = {H} s; median per call over {args.repeats} batches "
          f"of {args.calls} calls (C: {10 * args.calls})")
    print("  'sample' = set 7 inputs + doStep + get 6 outputs")
    print()
    print(f"{'FMI':>3} {'call':>7} {'fmpy [us]':>10} {'ctypes [us]':>12} {'C [us]':>8} "
          f"{'fmpy/ctypes':>12} {'ctypes/C':>9} {'real time 1/h':>14}")
    for version, what, fmpy_s, ctypes_s, c_s in rows:
        print(f"{version:>3} {what:>7} {fmpy_s * 1e6:>10.2f} {ctypes_s * 1e6:>12.2f} "
              f"{c_s * 1e6:>8.3f} {fmpy_s / ctypes_s:>12.2f} {ctypes_s / c_s:>9.1f} "
              f"{H / fmpy_s:>13.0f}x")
    print()
    print("real time 1/h: how many times faster than real time one controller sample runs "
          "through fmpy.")
    print()
    closed_loop_real_time_factors(args.closed_loop_duration, args.closed_loop_repeats)
    return 0


def closed_loop_real_time_factors(duration: float, repeats: int) -> None:
    """The push scenario's closed loop with the native discrete controller and with the
    exported FMU (FMI 2 and 3) through the import block, interleaved repeats, medians."""
    import statistics
    import time

    from diagrams.closed_loop import build_closed_loop, make_simulator, simulate
    from diagrams.config import ClosedLoopConfig

    with tempfile.TemporaryDirectory(prefix="sam-bench-loop-") as folder:
        variants = {"native controller": None}
        for version in (2, 3):
            variants[f"exported FMU, FMI {version}"] = str(
                export_controller_fmu(Path(folder) / f"controller{version}.fmu", version,
                                      windows=False))
        loops = {}
        for name, fmu in variants.items():
            config = ClosedLoopConfig()
            config.push.impulse = 30.0
            config.simulation.duration = duration
            config.controller.fmu = fmu
            loops[name] = build_closed_loop(config)
        seconds = {name: [] for name in loops}
        for _ in range(repeats):
            for name, closed_loop in loops.items():
                simulator = make_simulator(closed_loop)
                start = time.perf_counter()
                simulate(closed_loop, simulator=simulator)
                seconds[name].append(time.perf_counter() - start)
        reference = statistics.median(seconds["native controller"])
        print(f"closed loop: {duration:g} s push, 3-D plant, 400 Hz IMU, {repeats} interleaved "
              "repeats, medians")
        print(f"{'controller':<24}{'wall [s]':>10}{'real-time factor':>18}{'time / native':>15}")
        for name, values in seconds.items():
            median = statistics.median(values)
            print(f"{name:<24}{median:>10.3f}{duration / median:>17.1f}x"
                  f"{median / reference:>15.2f}")


if __name__ == "__main__":
    sys.exit(main())
