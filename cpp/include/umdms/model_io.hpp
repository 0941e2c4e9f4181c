// A model description as text, so that a model built in Python can be timed, shared or rebuilt by a
// C++ program without Python (bench/). One record per line, first word the kind:
//
//     umdms-model 1                      header and format version
//     nq 16
//     gravity 0 -9.81
//     rigid_body <x> <y> <theta> mass com_x com_y inertia
//     point_mass <x> <y> mass
//     rotational_spring <a> <b> stiffness damping rest_angle
//     translational_spring <point a> <point b> stiffness damping rest_length
//     rigid_offset <tx> <ty> <rx> <ry> <rtheta> offset_x offset_y
//     hinge <ax> <ay> <bx> <by>
//     fixed_coordinate <c> value
//     slider <x> <y> origin_x origin_y normal_x normal_y
//     force_input index
//     torque_input driven reaction
//     coordinate_output <c>
//     point_output <point>
//     linear_output n index_1 weight_1 … index_n weight_n
//     end
//
// A coordinate <c> is `q<i>` (free, index i into q) or `=<value>` (fixed to ground); a point is
// <x> <y> <theta> offset_x offset_y. Constraints, inputs and outputs are written in row (column)
// order, so reading adds them in the same order and gets the same rows. Numbers are written with 17
// significant digits: a model read back evaluates bit for bit like the one written.
#pragma once

#include <iosfwd>
#include <string>

#include "umdms/model.hpp"

namespace umdms {

void write_model(std::ostream& out, const ModelDescription& description);
std::string model_to_text(const ModelDescription& description);

// Throws std::invalid_argument naming the line and what is wrong; the Model constructor validates
// the contents.
ModelDescription read_model(std::istream& in);
ModelDescription model_from_text(const std::string& text);

}  // namespace umdms
