/* jolimas dataset ROOT -o DS: one machine-learning dataset from a batch's finished captures:
 * images, union masks and per-light instance masks per frame, COCO instance annotations (RLE),
 * splits by capture, and a dataset card. */
#ifndef JM_DATASET_H
#define JM_DATASET_H

int jm_cmd_dataset(int argc, char **argv);

#endif
