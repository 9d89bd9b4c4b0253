/* FMI 2.0 section 2.1: a source-code FMU compiled with FMI2_FUNCTION_PREFIX defines its
   functions under prefixed names (MyModel_fmi2DoStep), so that an importer can link several
   into one binary. The standard headers do it through their fmi2FullName; fmpy's copy of them
   drops the prefix. Included by fmi2_wrapper.c after fmi2Functions.h, this gives every entry
   point the prefix whichever header set the importer compiles with. */
#ifndef FMI2_PREFIX_H
#define FMI2_PREFIX_H

#ifdef FMI2_FUNCTION_PREFIX
#define FMI2_PREFIX_PASTE(a, b) a##b
#define FMI2_PREFIXED(a, b) FMI2_PREFIX_PASTE(a, b)
#undef fmi2GetTypesPlatform
#define fmi2GetTypesPlatform FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetTypesPlatform)
#undef fmi2GetVersion
#define fmi2GetVersion FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetVersion)
#undef fmi2SetDebugLogging
#define fmi2SetDebugLogging FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2SetDebugLogging)
#undef fmi2Instantiate
#define fmi2Instantiate FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2Instantiate)
#undef fmi2FreeInstance
#define fmi2FreeInstance FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2FreeInstance)
#undef fmi2SetupExperiment
#define fmi2SetupExperiment FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2SetupExperiment)
#undef fmi2EnterInitializationMode
#define fmi2EnterInitializationMode FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2EnterInitializationMode)
#undef fmi2ExitInitializationMode
#define fmi2ExitInitializationMode FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2ExitInitializationMode)
#undef fmi2Terminate
#define fmi2Terminate FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2Terminate)
#undef fmi2Reset
#define fmi2Reset FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2Reset)
#undef fmi2GetReal
#define fmi2GetReal FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetReal)
#undef fmi2GetInteger
#define fmi2GetInteger FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetInteger)
#undef fmi2GetBoolean
#define fmi2GetBoolean FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetBoolean)
#undef fmi2GetString
#define fmi2GetString FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetString)
#undef fmi2SetReal
#define fmi2SetReal FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2SetReal)
#undef fmi2SetInteger
#define fmi2SetInteger FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2SetInteger)
#undef fmi2SetBoolean
#define fmi2SetBoolean FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2SetBoolean)
#undef fmi2SetString
#define fmi2SetString FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2SetString)
#undef fmi2GetFMUstate
#define fmi2GetFMUstate FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetFMUstate)
#undef fmi2SetFMUstate
#define fmi2SetFMUstate FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2SetFMUstate)
#undef fmi2FreeFMUstate
#define fmi2FreeFMUstate FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2FreeFMUstate)
#undef fmi2SerializedFMUstateSize
#define fmi2SerializedFMUstateSize FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2SerializedFMUstateSize)
#undef fmi2SerializeFMUstate
#define fmi2SerializeFMUstate FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2SerializeFMUstate)
#undef fmi2DeSerializeFMUstate
#define fmi2DeSerializeFMUstate FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2DeSerializeFMUstate)
#undef fmi2GetDirectionalDerivative
#define fmi2GetDirectionalDerivative FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetDirectionalDerivative)
#undef fmi2EnterEventMode
#define fmi2EnterEventMode FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2EnterEventMode)
#undef fmi2NewDiscreteStates
#define fmi2NewDiscreteStates FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2NewDiscreteStates)
#undef fmi2EnterContinuousTimeMode
#define fmi2EnterContinuousTimeMode FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2EnterContinuousTimeMode)
#undef fmi2CompletedIntegratorStep
#define fmi2CompletedIntegratorStep FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2CompletedIntegratorStep)
#undef fmi2SetTime
#define fmi2SetTime FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2SetTime)
#undef fmi2SetContinuousStates
#define fmi2SetContinuousStates FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2SetContinuousStates)
#undef fmi2GetDerivatives
#define fmi2GetDerivatives FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetDerivatives)
#undef fmi2GetEventIndicators
#define fmi2GetEventIndicators FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetEventIndicators)
#undef fmi2GetContinuousStates
#define fmi2GetContinuousStates FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetContinuousStates)
#undef fmi2GetNominalsOfContinuousStates
#define fmi2GetNominalsOfContinuousStates FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetNominalsOfContinuousStates)
#undef fmi2SetRealInputDerivatives
#define fmi2SetRealInputDerivatives FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2SetRealInputDerivatives)
#undef fmi2GetRealOutputDerivatives
#define fmi2GetRealOutputDerivatives FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetRealOutputDerivatives)
#undef fmi2DoStep
#define fmi2DoStep FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2DoStep)
#undef fmi2CancelStep
#define fmi2CancelStep FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2CancelStep)
#undef fmi2GetStatus
#define fmi2GetStatus FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetStatus)
#undef fmi2GetRealStatus
#define fmi2GetRealStatus FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetRealStatus)
#undef fmi2GetIntegerStatus
#define fmi2GetIntegerStatus FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetIntegerStatus)
#undef fmi2GetBooleanStatus
#define fmi2GetBooleanStatus FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetBooleanStatus)
#undef fmi2GetStringStatus
#define fmi2GetStringStatus FMI2_PREFIXED(FMI2_FUNCTION_PREFIX, fmi2GetStringStatus)
#endif /* FMI2_FUNCTION_PREFIX */

#endif /* FMI2_PREFIX_H */
