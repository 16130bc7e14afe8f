#pragma once
// PI GCS 2.0 ASCII protocol, the pure part: formatting commands, parsing
// replies, error texts, and units. No sockets here (gcs_connection.h).
//
// The protocol as this bridge uses it (PI's public GCS 2.0 command reference):
//  - a command is one line: a mnemonic, then axis/value pairs separated by
//    spaces ("MOV X 1.5 Y -0.25"), terminated by LF; single-character
//    commands (#5 motion status, #7 ready, #24 stop) have no LF;
//  - set commands (MOV, HLT, STP, SVO, SPI, VLS, FRF) send no reply: the
//    caller asks `ERR?` to learn whether the controller accepted them;
//  - queries reply one line per item, "X=1.500000"; every line but the last
//    ends in " \n" (space, LF), the last in "\n";
//  - `ERR?` replies the last error code (an integer) and clears it; `#5`
//    replies a hexadecimal mask of moving axes (bit i = i-th axis);
//    `#7` replies the byte 0xB1 (ready) or 0xB0 (busy, e.g. referencing);
//    `VMO? <axes targets>` replies 1 when the target is reachable, 0 if not;
//    `ONT?`, `SVO?`, `FRF?` reply "X=1" per axis.
//  - hexapod units: mm for X Y Z (and the pivot R S T), degrees for U V W,
//    the rotations about the fixed X, Y, Z axes applied U first, then V, then W
//    (R = Rz(W) Ry(V) Rx(U): the stage convention of docs/stage.md).
#include <map>
#include <string>
#include <vector>

#include "semvs/common/status.h"
#include "semvs/stage/types.h"

namespace semvs::bridges {

// Single-character commands.
inline constexpr char kMotionStatus[] = "\x05";    // #5
inline constexpr char kReadyStatus[] = "\x07";     // #7
inline constexpr char kStopAll[] = "\x18";         // #24 (STP's one-byte form)
inline constexpr unsigned char kReadyByte = 0xB1;
inline constexpr unsigned char kBusyByte = 0xB0;

// GCS error codes the bridge treats specially.
inline constexpr int kErrNone = 0;
inline constexpr int kErrStoppedByCommand = 10;  // after HLT / STP: expected, not a fault

// A command line without its LF: "<mnemonic> A v A v ..." (values with 7 decimals).
std::string AxisCommand(const std::string& mnemonic, const std::vector<std::string>& axes,
                        const std::vector<double>& values);
// "<mnemonic> A 1 B 1 ..." (switches such as SVO take integers).
std::string AxisFlags(const std::string& mnemonic, const std::vector<std::string>& axes, int value);
// "<mnemonic> A B C" (queries of given axes, or HLT of given axes).
std::string AxisList(const std::string& mnemonic, const std::vector<std::string>& axes);

// True when `buffer` holds one complete reply (ends in LF not preceded by a space).
bool ReplyComplete(const std::string& buffer);

// "X=1.5 \nY=2\n" -> {X: 1.5, Y: 2}. Refuses malformed lines or non-numbers.
Result<std::map<std::string, double>> ParseAxisValues(const std::string& reply);
// The values of `axes` in order; refuses a reply missing one of them.
Result<std::vector<double>> ValuesOf(const std::string& reply, const std::vector<std::string>& axes);
// "3F" / "0x3F" -> 63.
Result<unsigned> ParseHexMask(const std::string& reply);
// "0" / "-5" -> int.
Result<int> ParseInt(const std::string& reply);

// A short description of a GCS error code (the common controller codes);
// "controller error" for codes not in the table.
std::string GcsErrorText(int code);
// "controller error 7 (position out of limits)".
std::string DescribeGcsError(int code);

// Stage coordinates (um, rad) <-> hexapod controller units (mm, deg).
std::vector<double> ToControllerUnits(const stage::Coords& q);
stage::Coords FromControllerUnits(const std::vector<double>& v);

}  // namespace semvs::bridges
