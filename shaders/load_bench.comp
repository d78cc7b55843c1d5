// load_bench.comp: reads of random 32-byte records, four ways, for tests/gpu/bench/
// load_bench.cpp (why the traversal fetches texels: host/gpu/texel_buffers.h). Every
// invocation reads `iterations` records at pseudo-random indices (each index depends on
// the previous record, so no read can be skipped) and writes the XOR of what it read.
#version 460
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;
layout(constant_id = 0) const uint MODE = 0u;  // 0..3, as below

layout(buffer_reference, std430, buffer_reference_align = 8) readonly buffer Words64 { uint64_t v[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) readonly buffer Words32 { uint v[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) writeonly buffer Out { uint v[]; };
layout(set = 0, binding = 0) uniform usamplerBuffer texels128;  // the records as RGBA32UI
layout(set = 0, binding = 1) uniform usamplerBuffer texels64;   // the same buffer as RG32UI

layout(push_constant, std430) uniform Push {
  uvec2 records;  // the record buffer's address
  uvec2 out_words;
  uint record_count;
  uint iterations;
} pc;

void main() {
  uint index = gl_GlobalInvocationID.x * 2654435761u;
  uint sum = 0u;
  for (uint i = 0u; i < pc.iterations; ++i) {
    index = index * 1664525u + 1013904223u;
    const uint r = ((index >> 8) ^ sum) % pc.record_count;
    uvec4 a, b;
    if (MODE == 0u) {  // buffer address, four 64-bit words
      Words64 w = Words64(pc.records);
      a = uvec4(unpackUint2x32(w.v[4u * r]), unpackUint2x32(w.v[4u * r + 1u]));
      b = uvec4(unpackUint2x32(w.v[4u * r + 2u]), unpackUint2x32(w.v[4u * r + 3u]));
    } else if (MODE == 1u) {  // buffer address, eight 32-bit words
      Words32 w = Words32(pc.records);
      a = uvec4(w.v[8u * r], w.v[8u * r + 1u], w.v[8u * r + 2u], w.v[8u * r + 3u]);
      b = uvec4(w.v[8u * r + 4u], w.v[8u * r + 5u], w.v[8u * r + 6u], w.v[8u * r + 7u]);
    } else if (MODE == 2u) {  // two RGBA32UI texels
      a = texelFetch(texels128, int(2u * r));
      b = texelFetch(texels128, int(2u * r + 1u));
    } else {  // four RG32UI texels
      a = uvec4(texelFetch(texels64, int(4u * r)).xy, texelFetch(texels64, int(4u * r + 1u)).xy);
      b = uvec4(texelFetch(texels64, int(4u * r + 2u)).xy, texelFetch(texels64, int(4u * r + 3u)).xy);
    }
    sum += (a.x ^ a.y ^ a.z ^ a.w ^ b.x ^ b.y ^ b.z ^ b.w) & 0xFFu;
  }
  Out(pc.out_words).v[gl_GlobalInvocationID.x] = sum;
}
