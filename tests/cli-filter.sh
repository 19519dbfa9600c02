#!/bin/sh
exit 77 # placeholder
