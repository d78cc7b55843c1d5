// wf_accumulate.comp: adds each finished path of the batch to its pixel. A batch holds
// each pixel at most once and batches run in sample order, so every pixel sums its
// samples in sample order: the image does not depend on scheduling.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require

#include "wavefront.glsl"

void main() {
  const uint path = item_index();
  if (path >= pc.p.path_count) return;
  const uint pixel = path_pixel(path);
  Vec4Ref image = Vec4Ref(SCENE.image);
  image.v[pixel] = vec4(image.v[pixel].xyz + Vec4Ref(SCENE.radiance).v[path].xyz, 0.0);
  UintRef cost = UintRef(SCENE.pixel_cost);
  const uint add = UintRef(SCENE.path_cost).v[path];
  const uint sum = cost.v[pixel] + add;
  cost.v[pixel] = sum < add ? 0xFFFFFFFFu : sum;  // saturating
}
