// The GGX lobe by per-pixel importance sampling (vkenv/models/mc.py): SAMPLES directions
// (ggx.glsl), each read at level 0, or at its filtered-importance-sampling level where
// FILTERED (specialisation constants 2 and 3, vkenv/uniforms.py ShaderConstants).
layout(constant_id = 2) const int SAMPLES = 16;
layout(constant_id = 3) const int FILTERED = 0;

vec4 mc_shade(MapsHit h) {
    vec3 R = normalize(h.str);
    float alpha = max(h.roughness * h.roughness, 1e-4);
    float face = FILTERED != 0 ? float(textureSize(env, 0).x) : 0.0;
    vec4 lobe = ggx_lobe(env, R, alpha, uint(SAMPLES), GGX_RANDOM,
                         uvec2(gl_FragCoord.xy), vec2(0.0), face);
    return lit(lobe.a > 0.0 ? lobe.rgb / lobe.a : textureLod(env, R, 0.0).rgb);
}
