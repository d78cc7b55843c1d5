// spirv.h: the SPIR-V modules compiled from shaders/ at build time and embedded in
// the library (cmake/shaders.cmake generates their definitions), so the executable
// needs no shader files at run time.
#pragma once
#include <cstdint>
#include <span>

namespace subcull::gpu::spirv {

// shaders/trace.comp with SC_FAST=1: doubles, 64-bit atomics, fp32 NaN preservation.
std::span<const std::uint32_t> trace_fast();
// shaders/trace.comp with SC_FAST=0: for devices without those features.
std::span<const std::uint32_t> trace_portable();

// The wavefront renderer's stages (shaders/wf_*.comp; render/gpu_render.h).
std::span<const std::uint32_t> wf_generate();
std::span<const std::uint32_t> wf_trace_fast();      // extend / connect, SC_FAST=1
std::span<const std::uint32_t> wf_trace_portable();  // extend / connect, SC_FAST=0
std::span<const std::uint32_t> wf_miss();
std::span<const std::uint32_t> wf_shade();
std::span<const std::uint32_t> wf_accumulate();

// Random record reads, four ways (tests/gpu/bench/load_bench.cpp).
std::span<const std::uint32_t> load_bench();
// Box tests and nothing else (tests/gpu/bench/gpu_trace_bench.cpp).
std::span<const std::uint32_t> slab_bench();

}  // namespace subcull::gpu::spirv
