/* A firmware-style main loop around an exported antislip controller.
 *
 * Each line of standard input is one sampling instant of the robot's sensors and commands,
 *     v,omega,v_d,omega_d,wheel_l,wheel_r
 * ([m/s], [rad/s], [m/s], [rad/s], [rad/s], [rad/s]); each line of standard output is the
 * torques the controller applies over the next interval, tau_l,tau_r [N m], printed with
 * %.17g (every bit of a double). The controller learns on line at every row, as
 * DHPController.step(..., learn=True) does. A line starting with '#', and a first line
 * starting with a letter (a header), are passed over. A row that is not six numbers, or that the step refuses (a NaN
 * or an infinite value), ends the loop with a message naming the row and exit code 2.
 *
 * Build (EXPORT is the folder `antislip export --format c --out EXPORT` wrote; make -C
 * runs in examples/embedded, so give it as an absolute path):
 *     make -C examples/embedded EXPORT=/path/to/EXPORT
 * or
 *     cc -std=c99 -O2 -fno-fast-math -ffp-contract=off -I EXPORT -o antislip_loop \
 *        main.c EXPORT/antislip_ctrl.c -lm
 * On a robot, the fgets/strtod below is the sensor read and the printf the motor write;
 * nothing else changes (no heap, the controller a static object of known size). */
#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>

#include "antislip_ctrl.h"

#define N_FIELDS 6

static antislip_ctrl_t ctrl; /* all the controller learns and remembers */

/* The six numbers of a row, or the number read before something else was found. */
static int parse_row(const char *line, double *x)
{
    const char *p = line;
    int i;
    for (i = 0; i < N_FIELDS; i++) {
        char *end;
        errno = 0;
        x[i] = strtod(p, &end);
        if (end == p || errno == ERANGE)
            return i;
        p = end;
        while (*p == ' ' || *p == '\t')
            p++;
        if (i < N_FIELDS - 1) {
            if (*p != ',')
                return i + 1;
            p++;
        }
    }
    while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')
        p++;
    return *p == '\0' ? N_FIELDS : N_FIELDS - 1;
}

int main(void)
{
    char line[512];
    long row = 0;
    int first = 1;
    antislip_ctrl_init(&ctrl);
    while (fgets(line, sizeof line, stdin) != NULL) {
        double x[N_FIELDS], tau[2];
        row++;
        if (line[0] == '#')
            continue;
        if (first && isalpha((unsigned char)line[0])) { /* the header */
            first = 0;
            continue;
        }
        first = 0;
        if (parse_row(line, x) != N_FIELDS) {
            fprintf(stderr, "row %ld: not six numbers v,omega,v_d,omega_d,wheel_l,wheel_r\n", row);
            return 2;
        }
        if (antislip_ctrl_step(&ctrl, x[0], x[1], x[2], x[3], x[4], x[5], 1, tau) != 0) {
            fprintf(stderr, "row %ld: an input is not finite; the controller refused it\n", row);
            return 2;
        }
        printf("%.17g,%.17g\n", tau[0], tau[1]);
    }
    return ferror(stdin) ? 2 : 0;
}
