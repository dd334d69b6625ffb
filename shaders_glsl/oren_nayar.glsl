#version 330 core
// oren_nayar: Oren-Nayar rough diffuse, the simplified vector form, lit per fragment.
// Twin of softrender.lighting.brdf_points (OREN_NAYAR); Lambert exactly at sigma = 0.
#include "common.glsl"

uniform float sigma;

#include "per_fragment.glsl"

#if defined FRAGMENT_SHADER
void main() {
    vec3 n = normalize(v_normal);
    vec3 V = normalize(eye - v_world);
    float s2 = sigma * sigma;
    float A = 1.0 - 0.5 * s2 / (s2 + 0.33);
    float B = 0.45 * s2 / (s2 + 0.09);
    float ndv = dot(n, V);
    vec3 total = ambient;
    for (int i = 0; i < light_count; ++i) {
        vec3 L, c;
        light_at(i, v_world, L, c);
        float ndl = dot(n, L);
        float k = max(ndl, 0.0);
        // A + B max(0, cos(phi_r - phi_i)) sin(alpha) tan(beta), in vector form
        if (ndl > 0.0)
            k *= A + B * (max(0.0, dot(L, V) - ndl * ndv) / max(ndl, ndv));
        total += c * k;
    }
    frag_color = clamp(vec4(v_color * total, surface_alpha(alpha, n, v_world)), 0.0, 1.0);
}
#endif
