/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * ATI calibration files (.cal, XML), read with expat as ATI's own ATIDAQ
 * library reads them (ftconfig.c, createCalibration), and the working
 * matrix that turns six gauge voltages into forces and torques.
 *
 *     <FTSensor Serial= BodyStyle= Family= NumGages="6" CalFileVersion=>
 *       <Calibration PartNumber= CalDate= ForceUnits= TorqueUnits=
 *                    DistUnits= [AngleUnits=]>      (one or more)
 *         <Axis Name="Fx" values="six numbers" max= scale=/>  x 6
 *         <BasicTransform Dx= Dy= Dz= Rx= Ry= Rz=/>
 *         <UserAxis Name="Fx" values="six numbers" max=/>    x 6, v1.1
 *       </Calibration>
 *     </FTSensor>
 *
 * Everything is returned in N (Fx Fy Fz), N·mm (Tx Ty Tz), mm and
 * degrees, whatever units the file uses. Rows are always Fx Fy Fz Tx Ty
 * Tz (the Axis rows are placed by their Name), columns the six gauges
 * G0..G5 in the order of the file's values.
 *
 * The working matrix C = Tool · Basic · B, where B is the basic matrix
 * (each Axis row's values / scale, converted to N and N·mm per volt),
 * Basic the file's BasicTransform and Tool the tool transform the caller
 * sets (none by default), each a 6x6 transform matrix as below. A version
 * 1.1 file's UserAxis rows hold Basic · B in the file's units: when they
 * are there they are compared with what this code computes, and a file
 * where they disagree is refused (see wb_atical_parse).
 *
 * The transform convention, ATI's (ftconfig.c, TTM()): a transform
 * (Dx, Dy, Dz, Rx, Ry, Rz) names a new frame whose origin is at
 * d = (Dx, Dy, Dz) in the old frame and whose orientation is
 *
 *     A = Rx(Rx) · Ry(Ry) · Rz(Rz)
 *
 * with Rx(a), Ry(a), Rz(a) the usual right-handed rotations by a about the
 * x, y, z axes (Rz(a) = [c -s 0; s c 0; 0 0 1]): rotate about x, then about
 * the new y, then about the newest z (moving axes; the same A as fixed
 * axes z, then y, then x). Forces and torques are moved into it by
 *
 *     F' = Aᵀ F,    T' = Aᵀ (T − d × F),
 *
 * so the 6x6 matrix is [Aᵀ 0; Aᵀ·S Aᵀ] with S F = −d × F. Examples: a pure
 * displacement d = (0, 0, 6.096) mm gives Tx' = Tx + 6.096 Fy and
 * Ty' = Ty − 6.096 Fx (the golden FT90017.cal); a pure rotation Rz = 90°
 * gives Fx' = Fy, Fy' = −Fx. With one angle only this equals the
 * "R = Rz·Ry·Rx about fixed x, then y, then z" reading; with two or more
 * it does not, and ATI's order is the one its UserAxis rows and tool
 * transforms are computed with.
 *
 * Units (case-insensitive; exact factors: 1 lbf = 4.4482216152605 N,
 * 1 in = 25.4 mm, g0 = 9.80665 m/s²):
 *   force   lbf lb, klbf klb, N, kN, kgf kg, gf g          (no mN: ATI has none)
 *   torque  lbf-in lb-in in-lb in-lbf, lbf-ft lb-ft ft-lb ft-lbf,
 *           N-m Nm, N-mm Nmm, kgf-cm kg-cm kgcm, kN-m kNm
 *   length  in, ft, m, cm, mm
 *   angle   degrees degree deg (the default), radians radian rad
 *
 * Stricter than ATI's library, which takes defaults where this refuses:
 * every Axis needs Name, values, max (> 0) and scale (non-zero); the
 * BasicTransform must be there with all six attributes; NumGages must be
 * 6; each row exactly six finite numbers; every Axis name Fx..Tz exactly
 * once; a second BasicTransform or an incomplete set of UserAxis rows is
 * an error. A silently defaulted scale or offset would give a wrong matrix
 * without a word. Other elements (BiasSlope, GainSlope, Thermistor: the
 * temperature compensation, which this code does not apply) and other
 * attributes are ignored, as are the Calibration elements not chosen.
 * DTDs may not declare entities.
 */

#include <stdbool.h>
#include <stddef.h>

#include "error.h"

typedef struct wb_atical wb_atical;

/* Rows of the matrix and of force/torque vectors. */
enum {
	WB_ATICAL_FX = 0,
	WB_ATICAL_FY,
	WB_ATICAL_FZ,
	WB_ATICAL_TX,
	WB_ATICAL_TY,
	WB_ATICAL_TZ,
	WB_ATICAL_AXES = 6,
	WB_ATICAL_GAUGES = 6,
};

/* A calibration file larger than this is refused (they are a few kB). */
#define WB_ATICAL_MAX_BYTES (4u << 20)

/*
 * A frame transform, as above: displacement in mm, angles in degrees,
 * Dx Dy Dz and Rx Ry Rz in that order.
 */
typedef struct wb_atical_transform {
	double d_mm[3];
	double r_deg[3];
} wb_atical_transform;

/* What the file says about itself. Strings are owned by the wb_atical,
 * NUL-terminated UTF-8, never NULL. */
typedef struct wb_atical_info {
	const char *serial;       /* FTSensor Serial */
	const char *body_style;   /* FTSensor BodyStyle */
	const char *family;       /* FTSensor Family */
	const char *file_version; /* FTSensor CalFileVersion; "" when absent */
	const char *part_number;  /* Calibration PartNumber */
	const char *cal_date;     /* Calibration CalDate, as written */
	const char *force_units;  /* the file's units, as it spells them */
	const char *torque_units;
	const char *dist_units;
	const char *angle_units; /* "degrees" when the file names none */
	unsigned index;          /* the Calibration chosen, 0-based */
	unsigned calibrations;   /* how many the file holds, >= 1 */
	/* Whether UserAxis rows were there and agreed with Basic · B, and
	 * the largest |difference| / tolerance over their 36 values (0..1;
	 * 0 when not checked). */
	bool user_axis_checked;
	double user_axis_worst;
} wb_atical_info;

/*
 * Parses len bytes of a calibration file in memory (buf is not kept; no
 * NUL needed), named name in errors (NULL: no name), and takes its
 * Calibration number index (0-based: 0 is the first, ATI's index 1).
 * Returns a new wb_atical with no tool transform, or NULL with errno set;
 * then *ret_err, when not NULL, says what and where: the line and, as the
 * field, the element concerned ("Axis Fz", "UserAxis Ty", "Calibration",
 * "BasicTransform", "FTSensor"; names from the file are cut and stripped
 * of unprintable bytes), EBADMSG for a bad file. Errors:
 *   not XML, truncated, wrong root element, DTD entity declarations,
 *   a missing element or attribute, NumGages other than 6, a row of other
 *   than six numbers or a value that is not a finite number, an axis name
 *   not in Fx..Tz or given twice, unknown units, scale zero, max <= 0,
 *   UserAxis rows disagreeing with the Axis rows and the BasicTransform
 *   (by more than 1e-4 of the row's largest value plus half a unit in the
 *   last digit printed: ATI computes in single precision and prints five
 *   decimals; any real mistake, such as a missing or doubled offset, a
 *   wrong unit, sign or row, is far larger), index out of range (ERANGE),
 *   input larger than WB_ATICAL_MAX_BYTES.
 */
wb_atical *wb_atical_parse(const void *buf, size_t len, unsigned index, const char *name,
                           wb_error *ret_err);

/* The same from the regular file at path, read whole; one larger than
 * WB_ATICAL_MAX_BYTES is refused from its size (EFBIG). */
wb_atical *wb_atical_read_file(const char *path, unsigned index, wb_error *ret_err);

/* Frees cal (NULL is fine); returns NULL. */
wb_atical *wb_atical_free(wb_atical *cal);

/* Name of row axis ("Fx" .. "Tz"), or NULL when axis >= 6. */
const char *wb_atical_axis_name(unsigned axis);

/* What the file says about itself; owned by cal, valid until its free. */
const wb_atical_info *wb_atical_get_info(const wb_atical *cal);

/*
 * The working matrix C (Tool · Basic · B), rows Fx Fy Fz in N/V and
 * Tx Ty Tz in N·mm/V, columns the gauges; what F = C (v − bias) uses.
 */
void wb_atical_matrix(const wb_atical *cal, double ret_per_v[6][6]);

/* The basic matrix B alone (values / scale in N/V and N·mm/V, no
 * transform at all). */
void wb_atical_basic_matrix(const wb_atical *cal, double ret_per_v[6][6]);

/* Rated loads (each Axis max), Fx Fy Fz in N, Tx Ty Tz in N·mm, > 0. */
void wb_atical_rated(const wb_atical *cal, double ret_n_nmm[6]);

/* The file's BasicTransform, converted to mm and degrees. */
void wb_atical_basic_transform(const wb_atical *cal, wb_atical_transform *ret_transform);

/* The tool transform set with wb_atical_set_tool_transform (all zero
 * when none). */
void wb_atical_tool_transform(const wb_atical *cal, wb_atical_transform *ret_transform);

/*
 * Sets the tool transform (mm, degrees; from the rig file), replacing any
 * earlier one (it does not add up, as ATI's SetToolTransform), or removes
 * it when tool is NULL. It applies on top of the BasicTransform. Returns
 * 0, or -EINVAL when a value is not finite (cal is then unchanged).
 */
int wb_atical_set_tool_transform(wb_atical *cal, const wb_atical_transform *tool);

/*
 * The 6x6 matrix of transform t, [Aᵀ 0; Aᵀ·S Aᵀ] (above), acting on
 * (Fx Fy Fz in N, Tx Ty Tz in N·mm). Angles that are whole multiples of
 * 90° give exact zeros and ones. 0, or -EINVAL when a value is not finite
 * (ret_m untouched).
 */
int wb_atical_transform_matrix(const wb_atical_transform *t, double ret_m[6][6]);

/*
 * One sample: ret_ft = C (gauge_v − bias_v). gauge_v six volts; bias_v six
 * volts or NULL for none; ret_ft Fx Fy Fz in N, Tx Ty Tz in N·mm. ret_ft
 * may be gauge_v.
 */
void wb_atical_apply(const wb_atical *cal, const double gauge_v[6], const double bias_v[6],
                     double ret_ft[6]);

/*
 * n samples: gauge_v[g] points to n volts of gauge g (six separate
 * columns, or one column-major block: v, v + n, ..., v + 5n). Writes
 * ret_ft[a][i] = row a of C (v_i − bias_v) for each axis a whose pointer
 * is not NULL (N or N·mm); other axes cost nothing. An output may be one
 * of the inputs (in place). Returns 0, or -EINVAL when n > 0 and a gauge
 * pointer is NULL (nothing written).
 */
int wb_atical_apply_array(const wb_atical *cal, const double *const gauge_v[6], size_t n,
                          const double bias_v[6], double *const ret_ft[6]);

/* The same for one axis (0..5, WB_ATICAL_FX..TZ) into ret_out (n values).
 * -EINVAL also for an axis >= 6 or a NULL ret_out with n > 0. */
int wb_atical_apply_axis(const wb_atical *cal, unsigned axis, const double *const gauge_v[6],
                         size_t n, const double bias_v[6], double *ret_out);

/* Saturation counts over n samples (wb_atical_saturation). */
typedef struct wb_atical_saturation {
	size_t samples;  /* samples with a gauge at a rail or an overload, once each */
	size_t rail;     /* samples with a gauge voltage <= rail_lo_v or >= rail_hi_v */
	size_t overload; /* samples with a component beyond its rated load */
} wb_atical_saturation;

/*
 * Counts the samples that cannot be trusted: some gauge voltage at or
 * beyond an ADC rail (v <= rail_lo_v or v >= rail_hi_v, raw volts, bias
 * not removed; a voltage that is not a finite number counts as railed),
 * or some calibrated component, bias removed, beyond its rated load in
 * magnitude (|F_a| > rated_a). The loads are those of the calibration's
 * own frame, Basic · B, without the tool transform: a tool offset moves
 * the torque's reference point away from the transducer, whose ratings
 * they are. gauge_v and bias_v as for wb_atical_apply_array. Returns 0,
 * or -EINVAL when the rails are not finite with rail_lo_v < rail_hi_v or
 * a pointer is NULL (ret untouched).
 */
int wb_atical_saturation_count(const wb_atical *cal, const double *const gauge_v[6], size_t n,
                               const double bias_v[6], double rail_lo_v, double rail_hi_v,
                               wb_atical_saturation *ret_saturation);
