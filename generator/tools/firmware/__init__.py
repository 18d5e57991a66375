"""Cortex-M4F firmware: cross-build the float firmware set, check the embedded contract, run
the self-test on QEMU. One module a job: toolchain (tools and the compile line), elf (reading
objects with pyelftools), contract (the checks, sizes and targets), qemu (the self-test
image), cli (robot-codegen firmware {build, test, check})."""
from .contract import (DERIVATIVE_FUNCTIONS, DERIVATIVE_TARGET_STACK, DERIVATIVE_TARGET_TEXT, LIBM_FLOAT,
                       SIZE_TARGETS, TARGET_FUNCTIONS, TARGET_STACK, TARGET_TEXT, analyse_object, build_model,
                       format_table)
from .qemu import build_image, run_qemu
from .toolchain import CPU_FLAGS, FirmwareError, compile_object

__all__ = ["DERIVATIVE_FUNCTIONS", "DERIVATIVE_TARGET_STACK", "DERIVATIVE_TARGET_TEXT", "LIBM_FLOAT", "SIZE_TARGETS", "TARGET_FUNCTIONS", "TARGET_STACK", "TARGET_TEXT", "analyse_object",
           "build_model", "format_table", "build_image", "run_qemu", "CPU_FLAGS", "FirmwareError",
           "compile_object"]
