// Set 0, binding 5: every object's material record, a storage buffer (vkenv/uniforms.py
// material_records packs it from each model's record, vkenv/materials.py): a header
// (x: the vec4s a record holds), then the records in object order. Vec4 0 of every
// record is (Kr, roughness), vec4 1 (the blurred mip level, 0, 0, 0); the pbr model's
// vec4 2 is (base colour, 1 to add multiple scattering) and vec4 3 (metallic, normal
// scale, occlusion strength, 1 where a normal map is bound).
#ifndef VKENV_MATERIAL_RECORDS_GLSL
#define VKENV_MATERIAL_RECORDS_GLSL

#include "object.glsl"

layout(set = 0, binding = 5, std430) readonly buffer Materials {
    uvec4 header;
    vec4 records[];
} materials;

// vec4 k of this object's record (its first vec4 is in the push block: one load)
vec4 material_vec4(int k) {
    return materials.records[int(obj.params.y) + k];
}

#endif
