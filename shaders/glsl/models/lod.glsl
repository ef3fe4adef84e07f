// The lecture's blurred mirror (vkenv/models/lod.py): one fixed level of the mip chain
// (the record's vec4 1 x).
vec4 lod_shade(MapsHit h) {
    return lit(textureLod(env, h.str, material_vec4(1).x).rgb);
}
