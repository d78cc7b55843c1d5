// wf_generate.comp: the generate stage: one camera ray per path slot of the batch (pixel
// first_pixel + i, sample sample_index), jittered in the pixel by path_random(bounce 0),
// and the path's state reset. The host sets the bounce-0 ray queue's record to all
// path_count slots; this kernel writes the queue's entries (slot i = path i).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require

#include "wavefront.glsl"

void main() {
  const uint path = item_index();
  if (path >= pc.p.path_count) return;
  const uint pixel = path_pixel(path);
  const uint width = SCENE.width;
  const uint x = pixel % width, y = pixel / width;
  const uint key = path_key_of(path);
  const float px = float(x) + path_random(key, 0u, SC_DIM_PIXEL_X);
  const float py = float(y) + path_random(key, 0u, SC_DIM_PIXEL_Y);
  Ray ray;
  ray.origin = SCENE.camera_origin.xyz;
  ray.tmin = 0.0;
  ray.dir = camera_ray_direction(SCENE.camera_forward.xyz, SCENE.camera_right.xyz, SCENE.camera_up.xyz, px, py,
                                 width, SCENE.height);
  ray.tmax = uintBitsToFloat(0x7F800000u);
  RayRef(SCENE.rays).v[path] = ray;
  Vec4Ref(SCENE.throughput).v[path] = vec4(1.0, 1.0, 1.0, 0.0);
  Vec4Ref(SCENE.radiance).v[path] = vec4(0.0);
  UintRef(SCENE.path_cost).v[path] = 0u;
  UintRef(SCENE.ray_queue).v[path] = path;
}
