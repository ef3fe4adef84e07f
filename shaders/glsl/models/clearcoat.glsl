// KHR_materials_clearcoat over the glTF material (vkenv/models/clearcoat.py says what the
// fields are; shaders/glsl/models.glsl calls it for the clearcoat model). The record's
// vec4 4: (clearcoat, its roughness, its normal map's scale, 1 where one is bound); set 2:
// clearcoat_map (R), clearcoat_roughness_map (G), clearcoat_normal_map.

// the light the coated surface reflects to the eye, from the glTF material's (light)
vec3 clearcoat_layer(vec3 light, PbrHit h) {
    vec4 c = material_vec4(4);
    float factor = clamp(c.x * texture(clearcoat_map, h.uv).r, 0.0, 1.0);
    float rough = clamp(c.y * texture(clearcoat_roughness_map, h.uv).g, 0.0, 1.0);
    vec3 n = h.n;  // without its own normal map the coat follows the surface, not the base's
    if (c.w > 0.5) {
        vec3 m = texture(clearcoat_normal_map, h.uv).xyz * 2.0 - 1.0;
        m.xy *= c.z;
        n = mapped_normal(h.v, n, h.tangent, m);
    }
    float nv = clamp(-dot(n, h.v), 1e-4, 1.0);
    float a = rough * rough;
    float bend = (1.0 - a) * (sqrt(1.0 - a) + a);  // pbr.glsl's dominant direction
    vec3 r = normalize(mix(n, reflect_above(h.v, n, h.ng), bend));
    vec3 radiance = prefiltered_light(env_direction(h.p, r), rough);
    vec2 ab = split_sum_at(nv, rough);
    float coat = DIELECTRIC_F0 * ab.x + ab.y;  // the coat's directional albedo
    float fresnel = DIELECTRIC_F0 + (1.0 - DIELECTRIC_F0) * pow(1.0 - nv, 5.0);
    return light * (1.0 - factor * fresnel) + factor * coat * radiance;
}
