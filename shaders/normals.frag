#version 330 core
// World-space normals as colour: each axis from [-1, 1] to [0, 1].
in vec3 v_normal_world;
out vec4 frag_color;

void main() {
    frag_color = vec4(normalize(v_normal_world) * 0.5 + 0.5, 1.0);
}
