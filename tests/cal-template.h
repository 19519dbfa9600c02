/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * An ATI calibration file for the tests, the golden run's FT90017 (a
 * Nano17 SI-25-0.25, version 1.1 with its UserAxis rows), with known line
 * numbers: test-atical's bad files are made from it, and the fuzz targets
 * of the repetition loader and import calibrate with it.
 */

static const char wb_test_cal_template[] =
	"<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
	"<FTSensor Serial=\"FT90017\" BodyStyle=\"Nano17\" Family=\"DAQ\" NumGages=\"6\" CalFileVersion=\"1.1\">\n"
	"  <Calibration PartNumber=\"SI-25-0.25\" CalDate=\"3/5/2026\" ForceUnits=\"N\" TorqueUnits=\"N-mm\" DistUnits=\"mm\" OutputMode=\"Ground Referenced Differential\">\n"
	"    <Axis Name=\"Fx\" values=\"    0.02925   -1.23063   -6.22303  102.93815    2.78030 -101.93068 \" max=\"25\" scale=\"5.41651440383645\"/>\n"
	"    <Axis Name=\"Fy\" values=\"    6.56048 -120.04458   -3.46657   58.81901   -2.64759   61.14595 \" max=\"25\" scale=\"5.41651440383645\"/>\n"
	"    <Axis Name=\"Fz\" values=\"   58.71772    1.20517   59.12667    1.76199   60.29935    0.34828 \" max=\"35\" scale=\"5.41651440383645\"/>\n"
	"    <Axis Name=\"Tx\" values=\"   -0.56269   -0.03506   18.36260    0.40652  -19.08388   -0.00608 \" max=\"250\" scale=\"0.965832440764422\"/>\n"
	"    <Axis Name=\"Ty\" values=\"  -20.81417   -0.30385   10.78255    0.08519   11.70203    0.14362 \" max=\"250\" scale=\"0.965832440764422\"/>\n"
	"    <Axis Name=\"Tz\" values=\"    0.35668   -9.86183    0.69144  -10.20305    0.26068  -10.56350 \" max=\"250\" scale=\"0.965832440764422\"/>\n"
	"    <BasicTransform Dx=\"0\" Dy=\"0\" Dz=\"6.096\" Rx=\"0\" Ry=\"0\" Rz=\"0\"/>\n"
	"    <UserAxis Name=\"Fx\" values=\"    0.00540   -0.22720   -1.14890   19.00450    0.51330  -18.81850 \" max=\"25\"/>\n"
	"    <UserAxis Name=\"Fy\" values=\"    1.21120  -22.16270   -0.64000   10.85920   -0.48880   11.28880 \" max=\"25\"/>\n"
	"    <UserAxis Name=\"Fz\" values=\"   10.84050    0.22250   10.91600    0.32530   11.13250    0.06430 \" max=\"35\"/>\n"
	"    <UserAxis Name=\"Tx\" values=\"    6.80088 -135.14012   15.11076   66.61858  -22.73872   68.81022 \" max=\"250\"/>\n"
	"    <UserAxis Name=\"Ty\" values=\"  -21.58342    1.07041   18.16769 -115.76323    8.98692  114.86628 \" max=\"250\"/>\n"
	"    <UserAxis Name=\"Tz\" values=\"    0.36930  -10.21070    0.71590  -10.56400    0.26990  -10.93720 \" max=\"250\"/>\n"
	"  </Calibration>\n"
	"</FTSensor>\n";
