// The lecture's rough surface (vkenv/models/blend.py): the sharp reflection and the
// blurred level (the record's vec4 1 x) blended by roughness.
vec4 blend_shade(MapsHit h) {
    vec3 c = texture(env, h.str).rgb * (1.0 - h.roughness)
           + textureLod(env, h.str, material_vec4(1).x).rgb * h.roughness;
    return lit(c);
}
