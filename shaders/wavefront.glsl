// wavefront.glsl: what every wavefront kernel (wf_*.comp) shares: the push constants,
// the buffer references of the path state, queues and scene (wavefront_layout.h), the
// path slot -> pixel mapping and the queue push.
//
// Needs, before inclusion: #version 460, GL_GOOGLE_include_directive,
// GL_EXT_buffer_reference(_uvec2).
#ifndef SUBCULL_WAVEFRONT_GLSL
#define SUBCULL_WAVEFRONT_GLSL

#include "shared/wavefront_layout.h"
#include "shared/path_shading.h"

layout(local_size_x = 256, local_size_y = 1, local_size_z = 1) in;  // SC_WF_GROUP_SIZE

layout(push_constant, std430) uniform Push { WavefrontPush p; } pc;

layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer SceneRef { WavefrontScene s; };
layout(buffer_reference, std430, buffer_reference_align = 16) buffer QueueRecordRef { QueueRecord v[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) buffer UintRef { uint v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) buffer Vec4Ref { vec4 v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) buffer RayRef { Ray v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) buffer HitRef { Hit v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer TriangleRef { Triangle v[]; };
layout(buffer_reference, std430, buffer_reference_align = 8) readonly buffer Uvec2Ref { uvec2 v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer MaterialRef { GpuMaterial v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer LightRef { EmissiveTriangle v[]; };

#define SCENE (SceneRef(pc.p.scene).s)

// The item index of this invocation (1D grids: at most 2^20 paths = 4096 groups).
uint item_index() { return gl_GlobalInvocationID.x; }

QueueRecordRef control() { return QueueRecordRef(SCENE.control); }
uint queue_record(uint bounce, uint queue) { return bounce * SC_WF_QUEUES + queue; }

// Appends a path to a queue of a bounce; keeps the record's dispatch size at
// ceil(count / group size), so the consuming stage dispatches indirectly from it.
void queue_push(UintRef queue, uint record, uint path) {
  QueueRecordRef c = control();
  const uint slot = atomicAdd(c.v[record].count, 1u);
  if (slot % SC_WF_GROUP_SIZE == 0u) atomicAdd(c.v[record].groups_x, 1u);
  queue.v[slot] = path;
}

uint path_pixel(uint path) { return pc.p.first_pixel + path; }
uint path_key_of(uint path) { return path_key(pc.p.seed, path_pixel(path), pc.p.sample_index); }

#endif  // SUBCULL_WAVEFRONT_GLSL
