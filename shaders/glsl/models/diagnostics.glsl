// The diagnostic models (vkenv/models/diagnostics.py): per-pixel data in place of the
// shading, unshaded and untone-mapped.

// the world-space direction the environment is read at: the reflected one,
// box-projected in a local environment (the reference integrator's input)
vec4 direction_shade(MapsHit h) {
    return vec4(normalize(world_lookup(h.p, h.r)), 1.0);
}

// the shading normal in world space, facing the eye; alpha 1 (coverage)
vec4 normal_shade(MapsHit h) {
    float ln = length(h.normal);
    vec3 n = ln > 0.0 ? h.normal / ln : vec3(0.0, 0.0, 1.0);
    n = h.front ? n : -n;
    return vec4(normalize(mat3(camera.inv_view) * n), 1.0);
}

// the view-space depth (distance along the view axis) and the object's number + 1
vec4 depth_shade(MapsHit h) {
    return vec4(-h.p.z, obj.params.x + 1.0, 0.0, 1.0);
}
