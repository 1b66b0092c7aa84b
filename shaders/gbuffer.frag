#version 330 core
// A G-buffer for deferred shading: each fragment's albedo, world position and normal, in three targets.
// The three render targets are written at once (the output's color = ["rgba8", "rgba32f", "rgba32f"]).
in vec3 v_position_world;
in vec3 v_normal_world;
in vec3 v_color;

layout(location = 0) out vec4 albedo;      // the picture
layout(location = 1) out vec4 position;    // world space, w = 1 where something was drawn
layout(location = 2) out vec4 normal;      // world space, unit length, facing the eye

void main() {
    vec3 n = normalize(v_normal_world);
    if (!gl_FrontFacing) n = -n;
    albedo = vec4(v_color, 1.0);
    position = vec4(v_position_world, 1.0);
    normal = vec4(n, 0.0);
}
