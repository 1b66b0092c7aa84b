#version 330 core
// A scene vertex shader: position and normal to world space, position to clip space.
// (better.vert is the same with the lecture's names.)
in vec3 position;        // model space
in vec3 normal;          // model space
in vec3 color;

uniform mat4 mM;         // model -> world
uniform mat4 mV;         // world -> view
uniform mat4 mP;         // view -> clip
uniform mat3 mN;         // normal matrix: inverse transpose of mM's upper 3x3

out vec3 v_position_world;
out vec3 v_normal_world;
out vec3 v_color;
out vec3 v_position_model;

void main() {
    vec4 world = mM * vec4(position, 1.0);
    v_position_world = world.xyz;
    v_normal_world = mN * normal;
    v_color = color;
    v_position_model = position;
    gl_Position = mP * (mV * world);
}
